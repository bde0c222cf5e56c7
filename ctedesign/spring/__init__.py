"""A CTE study through the beam chain: pipeline (static curve, fit, hysteresis and b1, then the elbow
experiments), verify (the beam model against the continuum of the printed part), export (the
printable solid of the simulated geometry, its walls and gaps) and calibration (rig CSVs,
least-squares calibration on the beam model, measured springs, joint reach).

Layer 6 (spring): imports the layers below it (errors ... study)."""
