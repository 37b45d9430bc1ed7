"""Stage 2, flying the generated aircraft in JSBSim: the simulator wrapper (`sim`), trim
(`trim`), replaying a control history (`replay`), the trajectory CSV format (`trajectory`) and
the JSBSim-against-reference-model check (`fidelity`), the turbulence as the aircraft meets it
(`turbulence`). It may import `aero` and the top-level helpers; no later stage.
"""
