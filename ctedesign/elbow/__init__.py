"""The elbow of seed 000: the antagonistic joint of two CTEs (joint, eqs 1-6), its requirements and
the validate checks (validation), the VSA model with its Lie derivatives (model, sympy), pole
placement (linear), the plant and the controllers of cases a/b/c (control) and the Sect. 6
experiments (experiments).

Layer 4 (elbow): imports errors, units, materials, references, checks, geometry and mechanics;
never the wrist."""
