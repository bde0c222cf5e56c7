"""Fingerprints of what a speed change must not move: sweep points (with and without
[requirements]), both printability searches and `validate` (curve and quadratic fit) on seeded
random variations of the bundled springs, as JSON. Run it on two checkouts and compare the files:

    PYTHONPATH=<old> python benches/fingerprint_results.py > old.json
    PYTHONPATH=<new> python benches/fingerprint_results.py > new.json
    cmp old.json new.json
"""

import dataclasses
import json
from pathlib import Path

import numpy as np

try:
    from ctedesign.sweep.points import evaluate_point
except ImportError:  # older versions, before the sweep's split into modules
    from ctedesign.sweep.core import evaluate_point
from ctedesign.geometry.printability import check_printability
from ctedesign.study.cte import load_study
from ctedesign.elbow.validation import validate_study

STUDIES = Path(__file__).resolve().parent.parent / "studies"


def variations(study, count: int, seed: int = 7):
    """Seeded thickness and interior control point changes (some break the design checks)."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        values = {"cte.thickness_mm": float(rng.uniform(2.0, 5.5))}
        for i in range(1, len(study.cte.control_points) - 1):
            values[f"cte.control_points[{i}][0]"] = study.cte.control_points[i][0] * float(rng.uniform(0.9, 1.1))
            values[f"cte.control_points[{i}][1]"] = study.cte.control_points[i][1] + float(rng.uniform(-0.08, 0.08))
        yield values


def fingerprint(study, point_id: int, values: dict) -> dict:
    entry = {"study": study.name, "values": values}
    for name, subject in (("row", study), ("row_without_requirements", dataclasses.replace(study, requirements=None))):
        row = evaluate_point(subject, point_id, values)
        row.pop("elapsed_s")
        entry[name] = row
    try:
        candidate = study.with_values(values)
        for sizes in (True, False):
            entry[f"printability_sizes_{sizes}"] = repr(check_printability(candidate.cte, candidate.export, sizes=sizes))
        for model in ("curve", "quadratic"):
            try:
                entry[f"validate_{model}"] = repr(validate_study(candidate, model=model).to_dict())
            except Exception as error:  # the same error before and after is the same result
                entry[f"validate_{model}"] = repr(error)
    except Exception as error:
        entry["error"] = repr(error)
    return entry


def main():
    found = []
    for name, count in (("elbow_tpu", 14), ("sweep_tpu", 14), ("elbow_abs", 8)):
        study = load_study(STUDIES / f"{name}.toml")
        found += [fingerprint(study, i, values) for i, values in enumerate(variations(study, count), start=1)]
    print(json.dumps(found, sort_keys=True, indent=0, default=repr))


if __name__ == "__main__":
    main()
