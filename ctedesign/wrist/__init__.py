"""The VS-Wrist (seed 001): the spring-lever-tendon transmission (transmission, closed form;
transmission_exudyn, the Exudyn model), kinematics (DH, IK/FK, double UJ), statics (Appendix A, K_u,
payload), control (eqs 22-27: motor references, P command, calibration), the P loop and the
Sect. 8.5 experiment with eq 28 (experiments), validation (`validate` of a wrist study), workspace
(reachability, limits and maps) and analysis (one call per `wrist` command).

Layer 4 (wrist): imports errors, units, references and checks; never the elbow."""
