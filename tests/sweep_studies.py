"""Small, fast sweep studies for the tests: the Table 2 TPU spring on a coarse mesh."""

import sqlite3
from pathlib import Path

from ctedesign.study.cte import load_study
from ctedesign.sweep.points import TIMING_COLUMNS
from ctedesign.sweep.store import DATABASE_NAME

from .conftest import STUDIES

#: the TPU study with a coarse mesh (10 elements, 5 deg steps: about 15 ms per point) and no
#: [requirements] (the joint checks cost about 0.1 s per point whatever the mesh)
COARSE_TPU = ((STUDIES / "elbow_tpu.toml").read_text().split("[requirements]")[0]
              .replace("step_deg = 1.0", "step_deg = 5.0").replace("elements = 40", "elements = 10"))

#: 12 points; with p2 at radius 24 mm, beams thicker than 3 mm overlap themselves (3 invalid points)
GRID_12 = """
[sweep]
[sweep.parameters]
"cte.thickness_mm" = [3.0, 4.0, 4.35, 5.0]
"cte.control_points[2][0]" = { range = [20.0, 24.0], count = 3 }
"""

#: 64 points, long enough to be killed part-way
GRID_64 = """
[sweep]
[sweep.parameters]
"cte.thickness_mm" = { range = [3.5, 5.5], count = 8 }
"cte.control_points[2][0]" = { range = [19.0, 23.0], count = 8 }
"""


def write_study(directory: Path, sweep_table: str, base: str = COARSE_TPU, name: str = "sweep.toml") -> Path:
    path = Path(directory) / name
    path.write_text(base + sweep_table)
    return path


def load(directory: Path, sweep_table: str, **kwargs):
    return load_study(write_study(directory, sweep_table, **kwargs))


def stored_rows(directory: Path, keep_timing: bool = False) -> list[dict]:
    """Every row of DIR/sweep.sqlite by point id, timing columns dropped unless asked for."""
    with sqlite3.connect(Path(directory) / DATABASE_NAME) as connection:
        cursor = connection.execute("SELECT * FROM points ORDER BY point_id")
        names = [d[0] for d in cursor.description]
        rows = [dict(zip(names, values)) for values in cursor]
    if not keep_timing:
        for row in rows:
            for column in TIMING_COLUMNS:
                row.pop(column)
    return rows
