"""ctedesign: compliant torsion elements for variable-stiffness joints.

Units everywhere inside the package: mm, N, MPa (N/mm^2), N*mm, rad, s, tonne.
"""

__version__ = "0.1.0"
