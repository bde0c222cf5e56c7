"""ctedesign: compliant torsion elements for variable-stiffness joints.

Units everywhere inside the package: mm, N, MPa (N/mm^2), N*mm, rad, s, tonne.

Layers, lowest first. A module imports only from its own package (or top-level module) and from
lower layers; two packages on one layer do not import each other. Each package's docstring names
its layer; tests/test_layout.py holds the code to this list.

  0  errors                                   the project's exceptions
  1  units fileio processes materials references  angles and magnitudes, atomic writes and the
                                              output rule, signals kept through native
                                              libraries and workers bound to their parent,
                                              built-in materials, smooth reference signals
  2  checks geometry                          a check's verdict and its table; the CTE's shape
  3  mechanics                                Exudyn statics and dynamics of a CTE, curve fits
  4  elbow wrist continuum                    the two joints (neither imports the other); the
                                              plane-stress and 3D FE of a part (the beam
                                              model's continuum roots, its oracles)
  5  study                                    TOML study files -> validated dataclasses
  6  spring                                   a CTE study through the beam chain, the continuum
                                              (verify), the export and the calibration
  7  optimize                                 the optimizer and its CTE and wrist problems
  8  sweep                                    parameter sweeps and their store
  9  report                                   text, JSON, plots and the study document
  10 cli_progress                             the progress line of long commands on stderr
  11 cli                                      the click commands (thin), by subject
"""

__version__ = "0.1.0"
