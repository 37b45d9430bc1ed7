"""Stage 1, the aircraft's aerodynamics and its JSBSim files: the wind-tunnel fits (`fits`), the
published longitudinal reference model (`model`), the lateral-directional model and its fit to the
tunnel data (`lateral`, `lateral_fit`), the 6-DoF reference equations (`sixdof`), the simulation
settings shared with the generated scripts (`physics`), the moving-air specs and MIL-spec numbers
(`wind`, which the generator's gust script uses too) and the XML generator (`xml`). It imports
only the top-level helpers (`paths`, `files`) and the package version; no later stage.
"""
