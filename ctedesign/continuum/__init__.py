"""The continuum of a printed part: gmsh meshing (mesher), scikit-fem plane-stress and extruded 3D
FE (plane_stress, solid, laws), the root zones of a CTE that the beam model's continuum roots are
condensed from (root_zones) and specimens (arc and filleted-root oracles of the beam model's stress).
The beam model against the continuum of a study is spring/verify.

Layer 4 (continuum): imports errors, geometry and mechanics (the root zone it builds)."""
