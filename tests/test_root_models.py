"""Elastic roots against continuum roots where the validity domain admits elastic roots: the seeded
scan of benches/bench_root_models.py, its worst case and the bound it sets
(ctedesign/mechanics/validity.py: H/R1 for elastic roots)."""

import importlib.util
from pathlib import Path

import pytest

from ctedesign.mechanics.validity import ELASTIC_ROOT_TORQUE_TOLERANCE, MAX_THICKNESS_PER_HUB_RADIUS, beam_validity

SCAN = Path(__file__).resolve().parent.parent / "benches" / "bench_root_models.py"
#: the scan's seed and, in it, the draw with the largest torque departure inside the domain as it
#: was before the H/R1 bound, and the draw with the largest departure within the bound
SEED, WORST_DRAW, WORST_INSIDE_DRAW = 0, 126, 107
#: the worst case's torque departure is above this (measured: +100.4 % at -15 deg; ABS, 5 beams,
#: H/R1 = 0.338, root angle 8.8 deg); the worst within the bound measured +3.5 % (H/R1 = 0.099)
WORST_DEPARTURE = 0.8


@pytest.fixture(scope="module")
def scan():
    spec = importlib.util.spec_from_file_location("bench_root_models_plain", SCAN)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def hub_check(study):
    return [c for c in beam_validity(study.cte).checks if c.name.startswith("hub H / R1")][0]


def test_the_scans_worst_case_is_outside_the_elastic_domain(scan):
    """Inside every other bound (root angle under 25 deg), elastic roots were far stiffer than the
    continuum roots; the H/R1 bound now puts the design outside."""
    study = scan.drawn_study(SEED, WORST_DRAW)
    row = scan.departure(WORST_DRAW, study)
    assert row is not None and max(abs(row.torque)) > WORST_DEPARTURE
    assert scan.departure(WORST_DRAW, study, bounded=True) is None
    assert not hub_check(study).passed


def test_the_worst_design_within_the_bound_keeps_the_tolerance(scan):
    study = scan.drawn_study(SEED, WORST_INSIDE_DRAW)
    assert hub_check(study).value <= MAX_THICKNESS_PER_HUB_RADIUS
    row = scan.departure(WORST_INSIDE_DRAW, study, bounded=True)
    assert row is not None
    assert max(abs(row.torque)) <= ELASTIC_ROOT_TORQUE_TOLERANCE
    assert row.stress >= -0.10  # the elastic root stress is not below the continuum roots' by more


@pytest.mark.slow
def test_every_scanned_design_within_the_bound_keeps_the_tolerance(scan):
    """The scan inside the bounded domain: the first two designs of seed 0 (draws 107 and 265,
    measured +3.5 % and +1.3 %; the bound admits few of the scan's draws)."""
    rows = scan.scan(2, seed=SEED, draws=300, bounded=True)
    assert [row.index for row in rows] == [WORST_INSIDE_DRAW, 265]
    for row in rows:
        assert max(abs(row.torque)) <= ELASTIC_ROOT_TORQUE_TOLERANCE, scan.row_text(row)
        assert row.stress >= -0.10, scan.row_text(row)
