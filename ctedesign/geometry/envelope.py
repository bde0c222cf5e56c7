"""The room a CTE must fit before it has a centre line: rings, width, beam count, printer.

A study whose ``[cte]`` leaves out ``thickness_mm`` and ``control_points`` describes a
:class:`DesignEnvelope`, a requirement that ``ctedesign optimize`` turns into a design
(:mod:`ctedesign.optimize.requirement`)."""

import math
from dataclasses import dataclass, field

from ..errors import DesignError
from .cte import SIZE_RANGE_MM, CTEDesign, PrintLimits

#: the ring radii of an envelope, innermost first
RING_RADII = ("bore_radius_mm", "inner_ring_radius_mm", "outer_ring_inner_radius_mm", "outer_ring_radius_mm")


@dataclass(frozen=True)
class DesignEnvelope:
    """Beam count, width B (mm), the four ring radii R_in < R1 < R2 < R_ext (mm) and the printer's
    limits: everything of a :class:`CTEDesign` but its thickness and centre line."""

    beams: int
    width_mm: float
    bore_radius_mm: float
    inner_ring_radius_mm: float
    outer_ring_inner_radius_mm: float
    outer_ring_radius_mm: float
    print_limits: PrintLimits = field(default_factory=PrintLimits)

    def __post_init__(self):
        if isinstance(self.beams, bool) or not isinstance(self.beams, int) or self.beams < 1:
            raise DesignError(f"cte.beams must be a positive whole number, got {self.beams!r}")
        low, high = SIZE_RANGE_MM
        for name in ("width_mm",) + RING_RADII:
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value <= high):
                raise DesignError(f"cte.{name} = {value:.4g} mm lies outside the sizes ctedesign models "
                                  f"({low:g} .. {high:g} mm)")
        for smaller, larger in zip(RING_RADII, RING_RADII[1:]):
            if not getattr(self, smaller) < getattr(self, larger):
                raise DesignError(f"cte.{larger} ({getattr(self, larger)} mm) must exceed "
                                  f"cte.{smaller} ({getattr(self, smaller)} mm)")

    @classmethod
    def of(cls, design: CTEDesign) -> "DesignEnvelope":
        """The envelope a design fills."""
        return cls(beams=design.beams, width_mm=design.width_mm, print_limits=design.print_limits,
                   **{name: getattr(design, name) for name in RING_RADII})

    @property
    def thinnest_ring_wall_mm(self) -> float:
        return min(self.inner_ring_radius_mm - self.bore_radius_mm, self.outer_ring_radius_mm - self.outer_ring_inner_radius_mm)

    @property
    def pitch_rad(self) -> float:
        """Angle between neighbouring beams, 2 pi / N (rad)."""
        return 2.0 * math.pi / self.beams

    def design(self, thickness_mm: float, control_points) -> CTEDesign:
        """The CTE of this envelope with thickness H (mm) and centre line ``((r_mm, phi_rad), ...)``
        (raises :class:`DesignError` for an invalid one)."""
        return CTEDesign(beams=self.beams, width_mm=self.width_mm, thickness_mm=float(thickness_mm),
                         control_points=tuple(map(tuple, control_points)), print_limits=self.print_limits,
                         **{name: getattr(self, name) for name in RING_RADII})
