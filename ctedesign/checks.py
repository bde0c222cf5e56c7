"""The verdict of a check: one row per requirement (:class:`Check`), the result of a validation
(:class:`ValidationResult`) and its fixed-width table. Shared by the elbow and the wrist validation."""

import math
from dataclasses import dataclass, field

from .units import finite_or_none


@dataclass(frozen=True)
class Check:
    """One row of the validation table; ``margin`` > 0 means room to spare, in ``unit``."""

    name: str
    required: str
    achieved: float
    margin: float
    unit: str
    passed: bool

    def to_dict(self) -> dict:
        return {"requirement": self.name, "required": self.required, "achieved": finite_or_none(self.achieved),
                "margin": finite_or_none(self.margin), "unit": self.unit, "passed": self.passed}


@dataclass
class ValidationResult:
    checks: list[Check]
    model: str
    preload_range_deg: tuple[float, float]
    reachable_stiffness_Nmm_per_rad: tuple[float, float] | None
    notes: list[str] = field(default_factory=list)
    subject: str = "joint"  # whose stiffness: "joint" (two CTEs) or "coupler" (the wrist)

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def to_dict(self) -> dict:
        return {
            "passed": self.passed,
            "model": self.model,
            "preload_range_deg": list(self.preload_range_deg),
            "reachable_stiffness_Nmm_per_rad": (None if self.reachable_stiffness_Nmm_per_rad is None
                                                else list(self.reachable_stiffness_Nmm_per_rad)),
            "checks": [c.to_dict() for c in self.checks],
            "notes": list(self.notes),
        }


def validation_table(result: ValidationResult) -> str:
    """Fixed-width pass/fail table, one row per requirement, verdict last."""
    rows = [f"{'requirement':<52} {'required':>12} {'achieved':>12} {'margin':>12} {'unit':<9} result"]
    for c in result.checks:
        rows.append(f"{c.name:<52} {c.required:>12} {_fmt(c.achieved):>12} {_fmt(c.margin):>12} "
                    f"{c.unit:<9} {'PASS' if c.passed else 'FAIL'}")
    if result.reachable_stiffness_Nmm_per_rad:
        lo, hi = result.reachable_stiffness_Nmm_per_rad
        rows.append(f"reachable {result.subject} stiffness {lo:.1f} .. {hi:.1f} N*mm/rad over allowed preloads in "
                    f"{result.preload_range_deg[0]:g} .. {result.preload_range_deg[1]:g} deg ({result.model})")
    rows.extend(f"note: {n}" for n in result.notes)
    failed = sum(not c.passed for c in result.checks)
    notes = f"; read the {len(result.notes)} note(s) above" if result.notes else ""
    rows.append(f"VERDICT: PASS (all requirements met{notes})" if result.passed
                else f"VERDICT: FAIL ({failed} of {len(result.checks)} requirements not met)")
    return "\n".join(rows)


def _fmt(value) -> str:
    if value is None or not math.isfinite(value):
        return "-"
    return f"{value:.1f}" if abs(value) >= 100 else f"{value:.4g}"


def verdict_line(failures: list[str], caveats: list[str] = ()) -> str:
    """The one vocabulary of a verdict: ``VERDICT: FAIL (what failed)``, ``VERDICT: PASS with N
    caveat(s) (what to read)`` or ``VERDICT: PASS``."""
    if failures:
        return f"VERDICT: FAIL ({'; '.join(failures)})"
    if caveats:
        return f"VERDICT: PASS with {len(caveats)} caveat(s) (read them before using the result)"
    return "VERDICT: PASS"
