"""Section stiffness of a wide CTE beam: the part's width and its thick curved bends.

A plane-stress beam (EI = E B H^3 / 12) is the Saint-Venant strip whose section may curl freely
through the width (anticlastic curvature -nu kappa). The printed beam is a strip of width B (out of
plane) several times its thickness H (in plane): where that curl is held, the strip bends as a plate
(plane strain through the width, E / (1 - nu^2)). With psi the fraction of the width that still curls
freely, the bending stiffness is EI (1 - nu^2 psi) / (1 - nu^2), between EI (psi = 1) and the
plane-strain bound EI / (1 - nu^2) (psi = 0). Two things hold the curl:

- a clamped root: the ring holds the root section flat through the width but for an edge layer of
  about H/2 at each free face; the curl returns over a boundary layer of length about B along the
  beam, psi_root = 1 - (1 - H/B) exp(-(d / (ROOT_LAYER_PER_WIDTH * B))^2) at a distance d from the
  nearer ring face (the layer's shape and length fitted to the 3D continuum of wide strips between
  rigid ends over B/H 3-10, L/B 1.5-10 and nu 0.35-0.45: within 0.4 % of its stiffness,
  tests/test_wide_section.py). The same layer holds the uniform Poisson contraction of an axial
  force, so EA carries the same factor with psi_root, and an elastic root's spring (the ring around
  the root, small against B) takes 1 / (1 - nu^2);
- a bend of centre-line radius R: the section is a strip of a cylindrical shell (radius R, wall H,
  length B along the axis), whose curl w(z) strains the hoop by w/R. The curl then obeys the beam on
  an elastic foundation D w'''' + (E H / R^2) w = 0 with the decay rate lambda = (3 (1 - nu^2))^(1/4)
  / sqrt(R H), free of moment and shear at both edges z = +-B/2: psi_bend is the mean of the free curl
  over the width, a closed form in lambda B / 2 (:func:`free_curl_fraction`), 1 for lambda B -> 0
  and 2 / (lambda B) for a wide strip. lambda^2 B^2 = sqrt(3 (1 - nu^2)) B^2 / (R H): Searle's
  parameter B^2 / (R H) of the anticlastic restraint, with the bend's radius as the curvature.

Both restraints together: psi = psi_root * psi_bend. A thick bend also bends differently from EI in
itself: plane elasticity (Golovin's curved bar) puts its pure-bending stiffness per length of centre
line at EI (1 - 2 t^2 / 15 - ...), t = H / (2 R): 0.93 EI at R = 1.5 H/2 (:func:`curved_bar_bending_factor`).
Winkler's A e R puts it 16 % above EI there; the plane-stress arcs between rigid ends side with the
elasticity solution (tests/test_wide_section.py).

A curved bar's extension is coupled with its bending: its fibres' lengths grow with their radius,
so a moment stretches the centroid's line, and the fibre that bending leaves unstretched (the neutral
axis of Winkler-Bach's curved bar) lies nearer the centre of curvature, at r_n = H / ln(r_o / r_i),
e = R - r_n = H^2 / (12 R) (1 + 4 t^2 / 15 + ...) inside the centroid (:func:`neutral_axis_offset_mm`).
A straight-beam element laid on the centroid's line misses that coupling; laid on the neutral axis
it carries it: the axial force then acts there. On the printable TPU spring (B/H 2.9, bends to R =
4 H/2, the beam meeting its continuum root zones), the plane-stress beam against the plane-stress
part at small strain: -5.3 % on the centroid's line, -1.7 % on the neutral axis; a radial centre line
(no bend) -0.9 % (tests/test_curved_beam_gap.py). The section's stress is taken about the centroid.

The model is the beam on that line with EI and EA of each element scaled by these factors (series
means over the element), on Exudyn's geometrically exact beam.

``section_model``: ``"wide_strip"`` (this module: the width, the curved bar's bending and neutral
axis), ``"curved_bar"`` (the curved bar's bending and neutral axis, plane stress through the width:
the plane-stress part's beam) or ``"plane_stress"`` (EI and EA of the plane section on the centre
line, the paper's beam model).
"""

import numpy as np

from .validity import MIN_BEND_RADIUS_PER_HALF_THICKNESS

#: how a beam's section stiffness is read (module docstring)
SECTION_MODELS = ("wide_strip", "curved_bar", "plane_stress")
#: the root's boundary layer of held curl: psi_root = 1 - (1 - H/B) exp(-(d / (this * B))^2) (fitted
#: to the 3D strip oracle, tests/test_wide_section.py)
ROOT_LAYER_PER_WIDTH = 0.45
#: samples per element of the stiffness profile (series mean)
PROFILE_SAMPLES = 16


def free_curl_fraction(half_width_decay: np.ndarray) -> np.ndarray:
    """Mean free anticlastic curl over a strip on an elastic foundation whose edges are free, as a
    fraction of the free strip's (psi_bend, -), of x = lambda B / 2: chi'''' + 4 lambda^4 chi = 0,
    chi = 1 and chi' = 0 at the edges, symmetric; the mean of chi over the width."""
    x = np.atleast_1d(np.asarray(half_width_decay, dtype=float))
    out = np.ones_like(x)
    wide = x > 30.0  # exp(-x) below round-off: the two edges' layers of length 1/lambda each
    small = x < 1e-4
    mid = ~(wide | small)
    if np.any(mid):
        xm = x[mid]
        ch, sh, co, si = np.cosh(xm), np.sinh(xm), np.cos(xm), np.sin(xm)
        # chi = a cosh(lz) cos(lz) + c sinh(lz) sin(lz): value 1 and slope 0 at lz = x
        m11, m12 = ch * co, sh * si
        m21, m22 = sh * co - ch * si, ch * si + sh * co
        det = m11 * m22 - m12 * m21
        a, c = m22 / det, -m21 / det
        out[mid] = (a * (sh * co + ch * si) + c * (ch * si - sh * co)) / (2.0 * xm)
    out[wide] = 1.0 / x[wide]
    return np.clip(out, 0.0, 1.0).reshape(np.shape(half_width_decay))


def bend_free_fraction(curvature_1_per_mm, width_mm: float, thickness_mm: float, nu: float) -> np.ndarray:
    """psi_bend (-) of a bend of centre-line curvature ``curvature_1_per_mm`` (module docstring)."""
    kappa = np.abs(np.asarray(curvature_1_per_mm, dtype=float))
    decay = (3.0 * (1.0 - nu**2)) ** 0.25 * np.sqrt(kappa / thickness_mm)  # lambda (1/mm)
    return free_curl_fraction(0.5 * width_mm * decay)


def root_free_fraction(distance_mm, width_mm: float, thickness_mm: float) -> np.ndarray:
    """psi_root (-) at ``distance_mm`` from the nearer ring face (module docstring)."""
    held = 1.0 - min(1.0, thickness_mm / width_mm)
    layer = np.maximum(np.asarray(distance_mm, dtype=float), 0.0) / (ROOT_LAYER_PER_WIDTH * width_mm)
    return 1.0 - held * np.exp(-layer**2)


def curved_bar_bending_factor(curvature_1_per_mm, thickness_mm: float) -> np.ndarray:
    """Pure-bending stiffness of a rectangular curved bar per length of its centre line over EI (-):
    plane elasticity (Golovin; Timoshenko & Goodier sec. 29: the sections turn by 8 M (b^2 - a^2) /
    (E B N) per radian of the bar), 3 (4 t^2 - (1 - t^2)^2 L^2) / (16 t^4) with t = H / (2 R) and
    L = ln((1 + t) / (1 - t)); 1 - 2 t^2 / 15 - t^4 / 21 below t = 0.02, where the difference loses
    digits. Bends tighter than the validity domain's R = 1.5 H/2 (folds among them) are taken at that
    radius."""
    kappa = np.abs(np.asarray(curvature_1_per_mm, dtype=float))
    t = np.atleast_1d(np.minimum(0.5 * thickness_mm * kappa, 1.0 / MIN_BEND_RADIUS_PER_HALF_THICKNESS))
    out = 1.0 - (2.0 / 15.0) * t**2 - t**4 / 21.0
    curved = t >= 0.02
    tc = t[curved]
    log = np.log1p(tc) - np.log1p(-tc)
    out[curved] = 3.0 * (4.0 * tc**2 - (1.0 - tc**2) ** 2 * log**2) / (16.0 * tc**4)
    return out.reshape(kappa.shape)


def neutral_axis_offset_mm(curvature_1_per_mm, thickness_mm: float) -> np.ndarray:
    """Signed distance (mm) from the centroid's line to a rectangular curved bar's neutral axis of
    bending, towards the centre of curvature (the sign of ``curvature_1_per_mm``, positive to the
    left of the tangent): e = R - H / ln((1 + t) / (1 - t)) with t = H / (2 R), R t^2 / 3 (1 + 4 t^2 / 15)
    below t = 0.02 (module docstring); bends tighter than the validity domain's R = 1.5 H/2 are taken
    at that radius."""
    kappa = np.asarray(curvature_1_per_mm, dtype=float)
    t = np.atleast_1d(np.minimum(0.5 * thickness_mm * np.abs(kappa), 1.0 / MIN_BEND_RADIUS_PER_HALF_THICKNESS))
    # e / (H / 2) = (1 - 2 t / L) / t
    out = t / 3.0 * (1.0 + 4.0 * t**2 / 15.0)
    curved = t >= 0.02
    tc = t[curved]
    out[curved] = (1.0 - 2.0 * tc / (np.log1p(tc) - np.log1p(-tc))) / tc
    return (0.5 * thickness_mm * out * np.sign(np.atleast_1d(kappa))).reshape(kappa.shape)


def curved_bar_scale(node_curvature_1_per_mm: np.ndarray, thickness_mm: float,
                     samples: int = PROFILE_SAMPLES) -> np.ndarray:
    """Per element of the nodes with centre-line curvature ``node_curvature_1_per_mm``: its bending
    stiffness over EI by Golovin's curved bar alone (series mean, curvature interpolated linearly)."""
    fraction = (np.arange(samples) + 0.5) / samples
    kappa = node_curvature_1_per_mm[:-1, None] + (node_curvature_1_per_mm[1:, None]
                                                  - node_curvature_1_per_mm[:-1, None]) * fraction
    return 1.0 / np.mean(1.0 / curved_bar_bending_factor(kappa, thickness_mm), axis=1)


def wide_strip_scale(node_arc_mm: np.ndarray, node_curvature_1_per_mm: np.ndarray, length_mm: float,
                     width_mm: float, thickness_mm: float, nu: float,
                     samples: int = PROFILE_SAMPLES) -> dict[str, np.ndarray]:
    """Per element of the nodes at arc lengths ``node_arc_mm`` (mm, measured from the hub's ring face,
    the outer ring's face at ``length_mm``) with centre-line curvature ``node_curvature_1_per_mm``:
    its bending and axial stiffness over the plane-stress section's, the series (harmonic) mean of
    the module docstring's factors sampled at ``samples`` points (curvature interpolated linearly)."""
    start, end = node_arc_mm[:-1, None], node_arc_mm[1:, None]
    fraction = (np.arange(samples) + 0.5) / samples
    s = start + (end - start) * fraction
    kappa = node_curvature_1_per_mm[:-1, None] + (node_curvature_1_per_mm[1:, None]
                                                  - node_curvature_1_per_mm[:-1, None]) * fraction
    root = root_free_fraction(np.minimum(s, length_mm - s), width_mm, thickness_mm)
    free = root * bend_free_fraction(kappa, width_mm, thickness_mm, nu)
    plane_strain = 1.0 / (1.0 - nu**2)
    bending = curved_bar_bending_factor(kappa, thickness_mm) * (1.0 - nu**2 * free) * plane_strain
    axial = (1.0 - nu**2 * root) * plane_strain
    return {"bending": 1.0 / np.mean(1.0 / bending, axis=1), "axial": 1.0 / np.mean(1.0 / axial, axis=1)}
