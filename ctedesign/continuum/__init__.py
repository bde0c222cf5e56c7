"""The continuum check of the beam model: gmsh meshing (mesher), scikit-fem plane-stress and
extruded 3D FE (plane_stress, solid, laws), verify (beam model against continuum on a study) and
specimens (arc and filleted-root oracles of the beam model's stress).

Layer 6 (continuum): imports errors, geometry and study (verify takes a loaded study)."""
