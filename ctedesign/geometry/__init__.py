"""Geometry of the CTE: spline centre line, CTE design and its validity checks, the printed outline
(root fillets), the solid, printability (walls and gaps of the outline) and the file formats
(exporters; step with OpenCascade).

Layer 2 (geometry): imports errors only."""

from .centerline import CenterLine, polar_to_xy, rotation_matrix
from .cte import CTEDesign, PrintLimits

__all__ = ["CenterLine", "CTEDesign", "PrintLimits", "polar_to_xy", "rotation_matrix"]
