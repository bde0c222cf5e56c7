"""A CTE study through the beam chain: pipeline (static curve, fit, hysteresis and b1, then the elbow
experiments), verify (the beam model against the continuum of the printed part), export (the
printable solid of the simulated geometry, its walls and gaps); a spring measured on the rig:
measurement (rig CSVs, the rig's sine), calibration (least-squares calibration on the beam model,
identifiability, the calibrated study), measured (the measured spring beside the model) and
joint_reach (the joint stiffness range the motors can set, Table 1).

Layer 6 (spring): imports the layers below it (errors ... study)."""
