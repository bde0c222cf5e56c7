"""The ``[sweep]`` table of a study: which design paths to vary and how to pick the points.

Each parameter is a design path (see :func:`ctedesign.study.cte.parse_path`) with either a list of
values (a grid axis) or bounds (sampled). A ``grid`` sweep is the Cartesian product of its axes; a
``latin_hypercube`` or ``sobol`` sweep draws ``samples`` points in the box of the bounded parameters
(seeded, scipy.stats.qmc) and crosses them with every combination of the listed values (e.g. each
sample in TPU and in PLA). Values are in the path's unit (mm, rad, MPa, ...).
"""

import math
from dataclasses import dataclass

from ..errors import StudyError
from ..mechanics.root_zone import ROOT_ZONE_EVALUATIONS

METHODS = ("grid", "latin_hypercube", "sobol")
#: most points of a sweep, in total over its axes and samples (at a few points per second a million
#: is days of work; the bound keeps a typo such as count = 100000000 from allocating gigabytes)
MAX_SWEEP_POINTS = 1_000_000
SAMPLING_METHODS = ("latin_hypercube", "sobol")


@dataclass(frozen=True)
class SweepParameter:
    """One swept design path: ``values`` (a grid axis) or ``bounds`` (low, high) to sample in."""

    path: str
    values: tuple = ()
    bounds: tuple[float, float] | None = None

    def __post_init__(self):
        if (self.bounds is None) == (not self.values):
            raise StudyError(f"sweep.parameters.{self.path}: give values or bounds, exactly one of them")
        if self.bounds is not None:
            low, high = self.bounds
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise StudyError(f"sweep.parameters.{self.path}: empty bounds [{low}, {high}] "
                                 "(low must be below high)")
        if len(set(self.values)) != len(self.values):
            raise StudyError(f"sweep.parameters.{self.path}: repeated values {list(self.values)}")

    @property
    def sampled(self) -> bool:
        return self.bounds is not None


@dataclass(frozen=True)
class SweepSettings:
    """Attributes:
        parameters: the swept paths, in the study's order (the last grid axis varies fastest).
        method: "grid", "latin_hypercube" or "sobol".
        samples: points drawn for the sampling methods (a power of 2 for sobol); None for grid.
        seed: seed of the sampler.
        root_zones: how continuum root zones are evaluated (ROOT_ZONE_EVALUATIONS): "direct" or
            "reduced" over the swept box.
    """

    parameters: tuple[SweepParameter, ...]
    method: str = "grid"
    samples: int | None = None
    seed: int = 0
    root_zones: str = "direct"

    def __post_init__(self):
        if self.root_zones not in ROOT_ZONE_EVALUATIONS:
            raise StudyError(f"sweep.root_zones must be one of {', '.join(map(repr, ROOT_ZONE_EVALUATIONS))}, "
                             f"got {self.root_zones!r}")
        if self.method not in METHODS:
            raise StudyError(f"sweep.method must be one of {', '.join(METHODS)}, got {self.method!r}")
        if not self.parameters:
            raise StudyError('sweep.parameters is empty: give at least one design path, e.g. '
                             '"cte.thickness_mm" = { range = [3.0, 6.0], count = 4 }')
        paths = [p.path for p in self.parameters]
        if len(set(paths)) != len(paths):
            raise StudyError(f"sweep.parameters: a design path is given twice ({', '.join(paths)})")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise StudyError(f"sweep.seed must be a whole number >= 0, got {self.seed!r}")
        sampled = [p.path for p in self.parameters if p.sampled]
        if isinstance(self.samples, int) and self.samples > MAX_SWEEP_POINTS:
            raise StudyError(f"sweep.samples is {self.samples}, more than a sweep may have ({MAX_SWEEP_POINTS} points)")
        combinations = math.prod(len(p.values) for p in self.parameters if not p.sampled)
        if combinations * (self.samples if isinstance(self.samples, int) and self.samples > 0 else 1) > MAX_SWEEP_POINTS:
            raise StudyError(f"sweep: {combinations} grid combinations{f' x {self.samples} samples' if self.samples else ''}"
                             f" is more points than a sweep may have ({MAX_SWEEP_POINTS})")
        if self.method == "grid":
            if sampled:
                raise StudyError(f"sweep.parameters.{sampled[0]}: bounds are for sampling "
                                 '(method = "latin_hypercube" or "sobol"); a grid needs values or range and count')
            if self.samples is not None:
                raise StudyError('sweep.samples is for method = "latin_hypercube" or "sobol", not a grid')
            return
        if not sampled:
            raise StudyError(f'sweep.method = "{self.method}" samples within bounds, but no parameter has '
                             'bounds (write e.g. "cte.thickness_mm" = { bounds = [3.0, 6.0] })')
        if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
            raise StudyError(f'sweep.samples must be a whole number >= 1 for method = "{self.method}", '
                             f"got {self.samples!r}")
        if self.method == "sobol" and self.samples & (self.samples - 1):
            raise StudyError(f"sweep.samples must be a power of 2 for sobol (balance of the sequence), "
                             f"got {self.samples}; try {1 << self.samples.bit_length()}")

    @property
    def grid(self) -> tuple[SweepParameter, ...]:
        return tuple(p for p in self.parameters if not p.sampled)

    @property
    def sampled(self) -> tuple[SweepParameter, ...]:
        return tuple(p for p in self.parameters if p.sampled)

    @property
    def point_count(self) -> int:
        """Number of points: the grid's combinations times the samples."""
        return math.prod(len(p.values) for p in self.grid) * (self.samples or 1)
