"""Command-line interface. Thin: parse, call one library function, print or write.

  group     the ``ctedesign`` group, the exit codes, the options and loading shared by the study commands
  types     option types: angles, lengths, stiffnesses (with units), bounded numbers
  output    the output rule checked before any work, files written as one set, JSON
  cte       curve, fit, validate, hysteresis, materials
  design    optimize, calibrate
  part      export, verify
  control   control elbow, control wrist
  document  report
  sweep     sweep, sweep-report
  wrist     wrist transmission, ik, fk, stiffness, workspace
  entry     main(): runs the group, turns every expected error into one line and an exit code

Layer 11 (cli): imports every layer below it."""

from . import control, cte, design, document, part, sweep, wrist  # noqa: F401  (each registers its commands)
from .entry import main
from .group import cli

__all__ = ["cli", "main"]
