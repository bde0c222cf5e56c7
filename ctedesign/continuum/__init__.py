"""The continuum of a printed part: gmsh meshing (mesher), scikit-fem plane-stress and extruded 3D
FE (plane_stress, solid, laws), the root zones of a CTE that the beam model's continuum roots are
condensed from (root_zones). The beam model against the continuum of a study is spring/verify; the
oracle specimens that referee the beam model's stress live with their users, in tests/specimens.py.

Layer 4 (continuum): imports errors, geometry and mechanics (the root zone it builds)."""
