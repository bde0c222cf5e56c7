"""The beam model with continuum roots against the plane-stress continuum of the whole printed part,
at small strain, all in plane stress (plane-stress zones; the section plane stress through the width):
neither the part's width nor the 3D zones enter (benches/bench_curved_beam_gap.py prints the table).
The part's fillets are smooth arcs, as verify meshes them.

- A radial centre line (the printable spring's rings, H and roots): the zones and the beam between
  them reproduce the part (measured -0.05 %).
- A strongly curved centre line (that of studies/elbow_tpu_printable_5beams.toml with four beams, H
  3.5 mm): the beam on the centre line reads 4.6 % soft (measured -4.55 %; the continuum taking over
  the curved middle of the beam closes it). The curved bar's beam (``section_model = "curved_bar"``:
  on Winkler-Bach's neutral axis, Golovin's bending) is within 3 % (measured -1.00 %).
"""

import dataclasses
import math

import pytest

from ctedesign.spring.verify import build_model
from ctedesign.study.cte import load_study

from .conftest import STUDIES

PROBE_RAD = math.radians(1.0)


def beam_over_part(study, section_model: str = "plane_stress") -> float:
    """Beam model's small-strain stiffness over the plane-stress part's, less 1 (-): plane-stress
    continuum zones; the part on P2 triangles of H/4 (0.1 % from H/8 on the spring)."""
    analysis = dataclasses.replace(study.analysis, step_rad=math.radians(0.5), root_model="continuum",
                                   section_model=section_model, min_angle_rad=-PROBE_RAD, max_angle_rad=PROBE_RAD)
    curve = study.torque_curve(analysis)
    beam = curve.stiffness_Nmm_per_rad[curve.at(0.0)]
    part = build_model(study, study.cte.thickness_mm / 4).linear(PROBE_RAD).torque_Nmm / PROBE_RAD
    return beam / part - 1.0


@pytest.fixture(scope="module")
def printable():
    return load_study(STUDIES / "elbow_tpu_printable.toml")


@pytest.fixture(scope="module")
def curved():
    return load_study(STUDIES / "elbow_tpu_printable_5beams.toml").replace_cte(beams=4)


def test_a_radial_beam_between_continuum_roots_matches_the_plane_stress_part(printable):
    radial = printable.replace_cte(control_points=[(r, 1.5) for r, _ in printable.cte.control_points])
    assert beam_over_part(radial) == pytest.approx(0.0, abs=0.015)


@pytest.mark.parametrize("section_model, low, high", [("plane_stress", -0.07, -0.04), ("curved_bar", -0.03, 0.0)])
def test_a_curved_beam_on_its_neutral_axis_matches_the_plane_stress_part(curved, section_model, low, high):
    assert low < beam_over_part(curved, section_model) < high
