"""Joint controllers and their closed-loop simulation.

- :mod:`.references`: smooth references with analytic derivatives (shared by every joint).
- :mod:`.linear`: pole placement of the Hurwitz polynomials of the outer tracking loops.
- :mod:`.elbow_model`: the elbow VSA model of seed 000 Sect. 5.1 and its Lie derivatives, derived
  symbolically (sympy).
- :mod:`.elbow`: the elbow plant (eqs 7-10, tabulated CTE torque), the controllers of cases a, b, c
  and the Sect. 6 experiments.
- :mod:`.wrist`: the VS-Wrist P loop (seed 001 Sect. 6) with its motors and quasi-static coupler,
  and the Sect. 8.5 circle experiment with the eq 28 stiffness identification.
"""
