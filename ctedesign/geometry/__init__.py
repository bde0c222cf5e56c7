"""Geometry of the CTE: spline centre lines, ring layout and validity checks."""

from .centerline import CenterLine, polar_to_xy, rotation_matrix
from .cte import CTEDesign, PrintLimits

__all__ = ["CenterLine", "CTEDesign", "PrintLimits", "polar_to_xy", "rotation_matrix"]
