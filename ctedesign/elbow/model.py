"""The elbow VSA model of seed 000 Sect. 5.1 and its Lie derivatives, derived with sympy.

Plant (eqs 7-10) with the quadratic CTE psi(e) = a2 e^2 + a1 e + b1 de/dt of both CTEs, rewritten in
theta = (theta_a - theta_b)/2, s = theta_a + theta_b and the joint stiffness k = 2 (a2 s + a1):

    J_q q''     = tau_e(q) - b_q q' - k (q - theta) - b_theta (q' - theta')
    J_theta th'' = -k (theta - q) - b_theta (theta' - q') + tau
    J_k k''     = -b_k k' - vartheta_k(q - theta, k) + tau_k

with J_theta = 2 J_m, J_k = J_m / (2 a2), b_theta = 2 b1, b_k = b1 / (2 a2), k0 = 2 a1,
vartheta_k = (k - k0)^2 / (8 a2) + a1 (k - k0) / (2 a2) + 2 a2 (q - theta)^2, tau = tau_a - tau_b,
tau_k = tau_a + tau_b and the gravity torque tau_e = -G sin q (q = 0 hanging down). State
x = (q, q', theta, theta', k, k'), input u = (tau, tau_k), outputs h_q = q, h_k = k - k0.

Everything the controllers need (L_f^i h_q for i <= 4, L_f^i h_k for i <= 2 and the L_g terms) is
derived here from f and g by differentiation, not transcribed: the printed formulas carry
extraction typos and omissions (see the issue note and tests/test_elbow_model.py). The paper writes
"= tau_e" in the third row of the (theta, s) model, where tau_k is meant; its L_f^3 h_q lacks the
term -k'(q - theta)/J_q, so L_{g_k} L_f^3 h_q = -(q - theta)/(J_q J_k) is missing from eq 50; its
L_f^2 h_k is not the drift of k'' (which is -(b_k k' + vartheta_k)/J_k); and b_k stands for b_q in the
third row of eq 31.
"""

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

from ..errors import StudyError

STATE_NAMES = ("q", "dq", "theta", "dtheta", "k", "dk")
PARAMETER_NAMES = ("J_q", "J_m", "b_q", "b1", "a1", "a2", "G")
#: the order of the values returned by :func:`lie_terms`
TERM_NAMES = ("Lf0_hq", "Lf1_hq", "Lf2_hq", "Lf3_hq", "Lf4_hq",
              "Lg_tau_Lf2_hq", "Lg_tauk_Lf2_hq", "Lg_tau_Lf3_hq", "Lg_tauk_Lf3_hq",
              "Lf0_hk", "Lf1_hk", "Lf2_hk", "Lg_tau_Lf1_hk", "Lg_tauk_Lf1_hk")


@dataclass(frozen=True)
class ModelParameters:
    """Constants of the controller's model (N, mm, s, rad).

    Attributes:
        link_inertia_Nmms2: J_q, link inertia about the joint axis (N*mm*s^2 = t*mm^2).
        motor_inertia_Nmms2: J_m, motor inertia reflected to the CTE inner ring (N*mm*s^2).
        link_damping_Nmms_per_rad: b_q, joint viscous friction (N*mm*s/rad).
        b1_Nmms_per_rad: b1 of eq 10, CTE viscous coefficient (N*mm*s/rad).
        a1_Nmm_per_rad, a2_Nmm_per_rad2: quadratic CTE coefficients of eq 10 (a2 > 0: stiffening).
        gravity_torque_Nmm: G in tau_e = -G sin q, the link's weight times its lever (N*mm).
    """

    link_inertia_Nmms2: float
    motor_inertia_Nmms2: float
    link_damping_Nmms_per_rad: float
    b1_Nmms_per_rad: float
    a1_Nmm_per_rad: float
    a2_Nmm_per_rad2: float
    gravity_torque_Nmm: float = 0.0

    def __post_init__(self):
        for name, unit in (("link_inertia_Nmms2", "N*mm*s^2"), ("motor_inertia_Nmms2", "N*mm*s^2"),
                           ("a1_Nmm_per_rad", "N*mm/rad"), ("a2_Nmm_per_rad2", "N*mm/rad^2")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise StudyError(f"model.{name} must be positive, got {value} {unit}")
        for name, unit in (("link_damping_Nmms_per_rad", "N*mm*s/rad"), ("b1_Nmms_per_rad", "N*mm*s/rad"),
                           ("gravity_torque_Nmm", "N*mm")):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise StudyError(f"model.{name} must be >= 0, got {value} {unit}")

    @property
    def vector(self) -> tuple[float, ...]:
        """Values in the order of :data:`PARAMETER_NAMES`."""
        return (self.link_inertia_Nmms2, self.motor_inertia_Nmms2, self.link_damping_Nmms_per_rad,
                self.b1_Nmms_per_rad, self.a1_Nmm_per_rad, self.a2_Nmm_per_rad2, self.gravity_torque_Nmm)

    @property
    def stiffness_inertia_Nmms2_per_rad(self) -> float:
        """J_k = J_m / (2 a2)."""
        return self.motor_inertia_Nmms2 / (2.0 * self.a2_Nmm_per_rad2)

    def perturbed(self, b1: float = 0.0, a2: float = 0.0, J_q: float = 0.0) -> "ModelParameters":
        """The model with relative errors (0.2 = +20 %) on b1, a2 and the link inertia."""
        return dataclasses.replace(self, b1_Nmms_per_rad=self.b1_Nmms_per_rad * (1 + b1),
                                   a2_Nmm_per_rad2=self.a2_Nmm_per_rad2 * (1 + a2),
                                   link_inertia_Nmms2=self.link_inertia_Nmms2 * (1 + J_q))

    def without_damping(self) -> "ModelParameters":
        """The model case a uses: the CTE damping b1 neglected."""
        return dataclasses.replace(self, b1_Nmms_per_rad=0.0)


@lru_cache(maxsize=1)
def symbolic_model():
    """(x, p, f, g): state and parameter symbols, drift f(x) (6) and input matrix g(x) (6 x 2)."""
    import sympy as sp  # here, not at the top: the other commands need not pay for importing it

    x = sp.symbols(STATE_NAMES, real=True)
    p = sp.symbols(PARAMETER_NAMES, positive=True)
    q, dq, theta, dtheta, k, dk = x
    J_q, J_m, b_q, b1, a1, a2, G = p
    J_theta, J_k, b_theta, b_k, k0 = 2 * J_m, J_m / (2 * a2), 2 * b1, b1 / (2 * a2), 2 * a1
    vartheta_k = (k - k0) ** 2 / (8 * a2) + a1 * (k - k0) / (2 * a2) + 2 * a2 * (q - theta) ** 2
    tau_e = -G * sp.sin(q)
    f = sp.Matrix([
        dq,
        (tau_e - b_q * dq - k * (q - theta) - b_theta * (dq - dtheta)) / J_q,
        dtheta,
        (-k * (theta - q) - b_theta * (dtheta - dq)) / J_theta,
        dk,
        (-b_k * dk - vartheta_k) / J_k,
    ])
    g = sp.zeros(6, 2)
    g[3, 0] = 1 / J_theta
    g[5, 1] = 1 / J_k
    return x, p, f, g


def lie_derivative(expression, field, x):
    """L_field expression = grad(expression) . field."""
    import sympy as sp

    return sp.expand(sum(sp.diff(expression, xi) * fi for xi, fi in zip(x, field)))


@lru_cache(maxsize=1)
def derived_terms() -> dict:
    """Symbolic L_f^i h_q (i = 0..4), L_f^i h_k (i = 0..2) and the L_g terms, by name."""
    import sympy as sp

    x, p, f, g = symbolic_model()
    h_q, h_k = x[0], x[4] - 2 * p[4]
    position = [h_q]
    for _ in range(4):
        position.append(lie_derivative(position[-1], f, x))
    stiffness = [h_k]
    for _ in range(2):
        stiffness.append(lie_derivative(stiffness[-1], f, x))
    terms = {f"Lf{i}_hq": e for i, e in enumerate(position)}
    terms.update({f"Lf{i}_hk": e for i, e in enumerate(stiffness)})
    for i in (2, 3):
        for j, name in enumerate(("tau", "tauk")):
            terms[f"Lg_{name}_Lf{i}_hq"] = sp.factor(lie_derivative(position[i], g[:, j], x))
    for j, name in enumerate(("tau", "tauk")):
        terms[f"Lg_{name}_Lf1_hk"] = sp.factor(lie_derivative(stiffness[1], g[:, j], x))
    # the relative degrees the controllers rely on (eqs 16, 19, 20): checked, not assumed
    for i in (0, 1):
        for j in range(2):
            if lie_derivative(position[i], g[:, j], x) != 0:
                raise ArithmeticError(f"L_g L_f^{i} h_q is not zero: the model is not the paper's")
    if any(lie_derivative(stiffness[0], g[:, j], x) != 0 for j in range(2)):
        raise ArithmeticError("L_g h_k is not zero: the model is not the paper's")
    return terms


@lru_cache(maxsize=1)
def lie_terms():
    """Compiled ``terms(x, p) -> tuple`` of floats in the order of :data:`TERM_NAMES`."""
    import sympy as sp

    x, p, _, _ = symbolic_model()
    terms = derived_terms()
    return sp.lambdify((x, p), [terms[name] for name in TERM_NAMES], modules="math", cse=True)


@lru_cache(maxsize=1)
def drift_and_input():
    """Compiled ``f(x, p)`` (6 values) and ``g(x, p)`` (6 x 2 nested lists) of the model."""
    import sympy as sp

    x, p, f, g = symbolic_model()
    return (sp.lambdify((x, p), list(f), modules="math"),
            sp.lambdify((x, p), g.tolist(), modules="math"))
