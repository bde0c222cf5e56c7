"""The VS-Wrist (seed 001): elastic transmission, parallel-manipulator kinematics, statics, stiffness
and open-loop control."""
