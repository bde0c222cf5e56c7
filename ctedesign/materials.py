"""Materials of printed springs, in mm-N-MPa-tonne units."""

from dataclasses import dataclass

from .errors import StudyError


@dataclass(frozen=True)
class Material:
    """A linear-elastic printing material.

    Attributes:
        name: label shown in reports.
        E_MPa: Young's modulus (MPa).
        nu: Poisson's ratio (-).
        stress_limit_MPa: allowable peak stress used for design (MPa).
        density_t_per_mm3: mass density (tonne/mm^3; 1e-9 t/mm^3 = 1000 kg/m^3).
        damping_Ns_per_mm: equivalent CTE damping coefficient where identified (N*s/mm), else None.
        source: where the values come from.
    """

    name: str
    E_MPa: float
    nu: float
    stress_limit_MPa: float
    density_t_per_mm3: float = 1.2e-9
    damping_Ns_per_mm: float | None = None
    source: str = ""

    def __post_init__(self):
        for field, value, unit in (
            ("E_MPa", self.E_MPa, "MPa"),
            ("stress_limit_MPa", self.stress_limit_MPa, "MPa"),
            ("density_t_per_mm3", self.density_t_per_mm3, "t/mm^3"),
        ):
            if not value > 0:
                raise StudyError(f"material.{field} must be positive, got {value} {unit}")
        if not -1.0 < self.nu < 0.5:
            raise StudyError(f"material.nu must lie in (-1, 0.5), got {self.nu}")
        if self.damping_Ns_per_mm is not None and self.damping_Ns_per_mm < 0:
            raise StudyError(f"material.damping_Ns_per_mm must be >= 0, got {self.damping_Ns_per_mm} N*s/mm")

    @property
    def G_MPa(self) -> float:
        """Shear modulus (MPa) of an isotropic material."""
        return self.E_MPa / (2.0 * (1.0 + self.nu))


BUILTIN_MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material(
            "ABS", E_MPa=1800.0, nu=0.35, stress_limit_MPa=42.5, density_t_per_mm3=1.04e-9,
            damping_Ns_per_mm=0.0025,
            source="seed 000 Sect. 4 (E, nu, stress limit) and Sect. 4.1 (damping, Recurdyn fit)",
        ),
        Material(
            "TPU", E_MPa=80.0, nu=0.45, stress_limit_MPa=8.0, density_t_per_mm3=1.21e-9,
            damping_Ns_per_mm=0.04,
            source="seed 000 Sect. 4 (E; 8 MPa limit includes the paper's 0.5 safety factor), "
            "Sect. 4.1 (damping); nu 0.45 and density typical of TPU 95A filament",
        ),
        Material(
            "PLA", E_MPa=3500.0, nu=0.36, stress_limit_MPa=25.0, density_t_per_mm3=1.24e-9,
            source="typical FDM PLA datasheet: E 3.5 GPa, tensile strength about 50 MPa "
            "with a 0.5 safety factor as the paper applies to TPU",
        ),
    )
}


def builtin_material(name: str) -> Material:
    """Return the built-in material called ``name`` (case-insensitive)."""
    for key, material in BUILTIN_MATERIALS.items():
        if key.lower() == str(name).lower():
            return material
    known = ", ".join(BUILTIN_MATERIALS)
    raise StudyError(f"material.name: unknown material {name!r} (built-in: {known})")
