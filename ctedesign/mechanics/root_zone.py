"""A beam root as a condensed piece of continuum: the ring with the junction of one beam.

Where a thick beam meets a soft ring obliquely and through fillets, neither a clamp nor a root
spring describes it: the ring wall bends and stretches under the beam's pull, and the wedge of
material on the acute side of an oblique root carries load. The ``"continuum"`` root model of the
beam statics replaces each root by what the continuum of the printed part (plane stress, or 3D with
``"continuum_3d"``) says about it (built by :mod:`ctedesign.continuum.root_zones`): the ring with
every beam's root zone cut at its first clean section (the width across the beam back to H),
condensed to that section loaded by a beam's section tractions. That gives, at the cut, a 3 x 3
stiffness for the beam's force and moment, and the linear stress field in the zone for each of the
three unit motions of the cut, from which the peak root stress of any state follows.

The zone is linear and small-strain in its own frame; the hub's zone turns rigidly with the hub.
All N roots of a ring move alike (cyclic symmetry: the beams are identical up to a rotation).
"""

from dataclasses import dataclass

import numpy as np

#: the ``[analysis] root_model`` values whose roots are zones of the printed part's continuum:
#: plane stress, or 3D through the width
CONTINUUM_ROOT_MODELS = ("continuum", "continuum_3d")
#: how a sweep or an optimisation evaluates continuum root zones: each design's own FE ("direct"),
#: or a smooth reduced model fitted to the FE of seeded sample designs over its box ("reduced",
#: ctedesign.continuum.reduced_zones)
ROOT_ZONE_EVALUATIONS = ("direct", "reduced")
#: sides of a beam: the hub (inner ring, turned by the drive) and the outer ring (held)
ROOT_SIDES = ("hub", "outer")


@dataclass(frozen=True, eq=False)
class RootZone:
    """One ring's root zone of beam 0, condensed to the beam's cut section.

    Attributes:
        side: ``"hub"`` or ``"outer"``.
        arc_mm: arc length along the centre line (from its start on the inner ring) of the cut
            section where the beam model takes over.
        stiffness: 3 x 3 stiffness of the zone at the cut for the generalised motion (ux mm, uy mm,
            rotation rad) of the cut section relative to its ring, in the part's x, y axes: rows
            force x (N), force y (N), moment about the cut point (N*mm). Symmetric.
        stress_points_mm: (P, 2) points of the zone (in-plane coordinates) where the stress is sampled.
        stress_modes_MPa: (3, C, P) stress at the points for a unit of each generalised motion (per
            mm, per mm, per rad): plane stress (C = 3: sigma_xx, sigma_yy, sigma_xy) or 3D (C = 6:
            sigma_xx, sigma_yy, sigma_zz, sigma_xy, sigma_yz, sigma_zx).
        dofs: degrees of freedom of the continuum model it was condensed from.
    """

    side: str
    arc_mm: float
    stiffness: np.ndarray
    stress_points_mm: np.ndarray
    stress_modes_MPa: np.ndarray
    dofs: int

    def peak_stress_MPa(self, motion: np.ndarray) -> np.ndarray:
        """Largest von Mises stress (MPa) in the zone for cut motions ``motion`` (..., 3) in the
        zone's frame (mm, mm, rad)."""
        sigma = np.tensordot(np.asarray(motion, dtype=float), self.stress_modes_MPa, axes=(-1, 0))
        return von_mises_MPa(sigma).max(axis=-1, initial=0.0)

    def energy_Nmm(self, motion: np.ndarray) -> np.ndarray:
        """Strain energy (N*mm) stored in the zone for cut motions ``motion`` (..., 3)."""
        motion = np.asarray(motion, dtype=float)
        return 0.5 * np.einsum("...i,ij,...j->...", motion, self.stiffness, motion)


def von_mises_MPa(sigma: np.ndarray) -> np.ndarray:
    """Von Mises stress (MPa) of stress components (..., C, P) in :class:`RootZone`'s order: plane
    stress (C = 3) or 3D (C = 6); shape (..., P)."""
    if sigma.shape[-2] == 3:
        sxx, syy, sxy = sigma[..., 0, :], sigma[..., 1, :], sigma[..., 2, :]
        return np.sqrt(sxx**2 - sxx * syy + syy**2 + 3.0 * sxy**2)
    sxx, syy, szz, sxy, syz, szx = (sigma[..., c, :] for c in range(6))
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3.0 * (sxy**2 + syz**2 + szx**2))
