"""Printable export of a study: the solid of exactly the simulated geometry, its measured walls and
gaps, and the printability limits it breaks.

An invalid solid raises :class:`DesignError`. Broken printability limits do not raise: they are
listed in :attr:`ExportResult.problems` for the caller to refuse or override.
"""

from dataclasses import dataclass

from ..geometry.exporters import OUTLINE_FORMATS, dxf_bytes, stl_bytes, threemf_bytes
from ..geometry.outline import cte_outline
from ..geometry.printability import FeatureSizes, check_printability
from ..geometry.solid import CTESolid, extrude_outline
from ..mechanics.validity import beam_validity
from ..study.cte import Study

#: 1 tonne in grams, for the printed mass
GRAMS_PER_TONNE = 1e6


@dataclass(frozen=True, eq=False)
class ExportResult:
    """The solid of a study and what was measured on it."""

    study: Study
    solid: CTESolid
    features: FeatureSizes
    problems: tuple[str, ...]  # printability limits broken (overridable)
    warnings: tuple[str, ...]  # the design's beam-model warnings

    @property
    def printable(self) -> bool:
        return not self.problems

    def stl(self) -> bytes:
        return stl_bytes(self.solid.mesh)

    def threemf(self) -> bytes:
        """3MF of the solid: the object named after the study, its base material the study's."""
        return threemf_bytes(self.solid.mesh, self.study.name, self.study.material.name)

    def step(self) -> bytes:
        """STEP (AP214, mm) of the exact solid; needs the ``[cad]`` extra (OpenCascade)."""
        from ..geometry.step import cte_solid, step_bytes

        return step_bytes(cte_solid(self.study.cte, self.study.export), self.study.name)

    def outline(self, suffix: str) -> bytes:
        """The planar outline in the format of ``suffix`` (a key of OUTLINE_FORMATS)."""
        outline = self.solid.outline
        if suffix.lower() == ".dxf":
            return dxf_bytes(outline.contours, outline.circles, self.study.export.tolerance_mm)
        return OUTLINE_FORMATS[suffix.lower()](outline.contours)

    def summary(self) -> dict:
        """Key numbers, units in the keys."""
        design = self.study.cte
        limits = design.print_limits
        low, high = self.solid.mesh.bounds
        wall, gap = self.features.wall, self.features.gap
        validity = beam_validity(design, self.study.analysis.root_model)
        return {
            "study": self.study.name,
            "material": self.study.material.name,
            "tolerance_mm": self.study.export.tolerance_mm,
            "area_mm2": self.solid.outline.area_mm2,
            "volume_mm3": self.solid.volume_mm3,
            "mass_g": self.solid.volume_mm3 * self.study.material.density_t_per_mm3 * GRAMS_PER_TONNE,
            "bbox_min_mm": low.tolist(),
            "bbox_max_mm": high.tolist(),
            "triangles": self.solid.triangles,
            "genus": self.solid.genus,
            "root_fillet_mm": self.study.root_fillet_mm,
            "fillet_area_mm2": self.solid.outline.fillet_area_mm2,
            "min_wall_mm": None if wall is None else wall.size_mm,
            "min_wall_where": None if wall is None else wall.where,
            "min_gap_mm": None if gap is None else gap.size_mm,
            "min_gap_where": None if gap is None else gap.where,
            "searched_up_to_mm": self.features.searched_mm,
            "nozzle_mm": limits.nozzle_mm,
            "limit_min_wall_mm": limits.min_wall_mm,
            "limit_min_gap_mm": limits.min_gap_mm,
            "printable": self.printable,
            "problems": list(self.problems),
            "in_validity_domain": validity.inside,
            "validity": validity.summary(),
            "warnings": list(self.warnings),
        }


def export_study(study: Study) -> ExportResult:
    """Outline, solid and printability of ``study``; raises DesignError for an invalid solid."""
    design, options = study.cte, study.export
    solid = extrude_outline(cte_outline(design, options))
    printability = check_printability(design, options, solid.outline)
    return ExportResult(study, solid, printability.features, printability.problems, tuple(design.warnings()))
