"""The beam model with continuum roots against the plane-stress continuum of the whole printed part,
at small strain, all in plane stress (plane-stress section and zones): neither the part's width nor
the 3D zones enter (benches/bench_curved_beam_gap.py prints the full table).

- A radial centre line (the printable spring's rings, H and roots): the zones and the beam between
  them reproduce the part (measured -0.90 % at H = 3.5 mm, -0.38 % at 2 mm).
- The printable spring's curved centre line: the beam model reads 5.2 % soft (measured -5.23 % at
  H = 3.5 mm, -3.34 % at 2, -2.01 % at 1.2). Moving the zones' cuts by 1 H changes it by 0.3 %; the
  continuum taking over the curved middle of the beam closes it: the curved thick beam, not the
  zones. Held as an expected failure until the beam model sees it.
"""

import dataclasses
import math

import pytest

from ctedesign.spring.verify import build_model
from ctedesign.study.cte import load_study

from .conftest import STUDIES

PROBE_RAD = math.radians(1.0)


def beam_over_part(study) -> float:
    """Beam model's small-strain stiffness over the plane-stress part's, less 1 (-): plane-stress
    section and continuum zones; the part on P2 triangles of H/4 (0.1 % from H/8 on the spring)."""
    analysis = dataclasses.replace(study.analysis, step_rad=math.radians(0.5), root_model="continuum",
                                   section_model="plane_stress", min_angle_rad=-PROBE_RAD, max_angle_rad=PROBE_RAD)
    curve = study.torque_curve(analysis)
    beam = curve.stiffness_Nmm_per_rad[curve.at(0.0)]
    part = build_model(study, study.cte.thickness_mm / 4).linear(PROBE_RAD).torque_Nmm / PROBE_RAD
    return beam / part - 1.0


@pytest.fixture(scope="module")
def printable():
    return load_study(STUDIES / "elbow_tpu_printable.toml")


def test_a_radial_beam_between_continuum_roots_matches_the_plane_stress_part(printable):
    radial = printable.replace_cte(control_points=[(r, 1.5) for r, _ in printable.cte.control_points])
    assert beam_over_part(radial) == pytest.approx(0.0, abs=0.015)


@pytest.mark.xfail(strict=True, reason="the curved thick beam reads 5.2 % soft against the plane-stress part "
                                       "(benches/bench_curved_beam_gap.py); cause not yet in the beam model")
def test_the_printable_springs_curved_beam_matches_the_plane_stress_part_within_3_percent(printable):
    assert beam_over_part(printable) == pytest.approx(0.0, abs=0.03)
