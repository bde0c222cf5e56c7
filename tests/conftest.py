"""Shared fixtures. The whole test session runs with progress lines off (also in the commands the
tests start as subprocesses): a progress line appears after a time, so a test that counts output
lines would otherwise pass or fail with the machine's load. Tests of the progress output set their
own interval with monkeypatch."""

import math
import os
from pathlib import Path

import numpy as np
import pytest

from ctedesign.cli_progress import INTERVAL_ENV, INTERVAL_OFF
from ctedesign.study.cte import load_study

os.environ[INTERVAL_ENV] = INTERVAL_OFF

STUDIES = Path(__file__).resolve().parent.parent / "studies"
TABLE2_POINTS = ((10.00, 1.27), (11.33, 1.33), (23.19, 1.70), (25.50, 1.37), (35.36, 1.71), (41.00, 1.73))
RINGS = dict(bore_radius_mm=6.5, inner_ring_radius_mm=10.0, outer_ring_inner_radius_mm=41.0,
             outer_ring_radius_mm=46.0)
DEG15 = math.radians(15.0)


@pytest.fixture(scope="session")
def abs_study():
    return load_study(STUDIES / "elbow_abs.toml")


@pytest.fixture(scope="session")
def tpu_study():
    return load_study(STUDIES / "elbow_tpu.toml")


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture(scope="session")
def wrist_study():
    from ctedesign.study.wrist import load_wrist_study

    return load_wrist_study(STUDIES / "wrist.toml")


def interrupt_cte_scoring(monkeypatch, at_call: int):
    """Make the CTE optimisation's ``at_call``-th candidate raise KeyboardInterrupt (Ctrl-C in the
    middle of a run); returns the original scoring to restore with monkeypatch.setattr."""
    from ctedesign.optimize.cte import CTEProblem

    score, calls = CTEProblem.score, []

    def interrupted_score(self, values, candidate):
        calls.append(1)
        if len(calls) == at_call:
            raise KeyboardInterrupt
        return score(self, values, candidate)

    monkeypatch.setattr(CTEProblem, "score", interrupted_score)
    return score
