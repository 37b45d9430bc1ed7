"""Simulation settings shared by the Python wrapper and the generated standalone scripts.

Chosen by measurement (`tools/measure_integrators.py`): see docs/AIRCRAFT.md, "Physics settings".
"""

from __future__ import annotations

#: Agent control step of the published runs (s).
CONTROL_DT = 0.01
#: JSBSim frames per control step; JSBSim's dt is CONTROL_DT / FRAMES_PER_STEP.
FRAMES_PER_STEP = 4
JSBSIM_DT = CONTROL_DT / FRAMES_PER_STEP

#: JSBSim integrators: 1 Euler, 2 trapezoidal, 3/4/5 Adams-Bashforth 2/3/4.
INTEGRATORS = {
    "simulation/integrator/rate/rotational": 5,
    "simulation/integrator/rate/translational": 5,
    "simulation/integrator/position/rotational": 5,
    "simulation/integrator/position/translational": 5,
}

#: Altitude of every start (m). High enough that nothing is near the ground; the aircraft has no
#: ground reactions, so the environment ends episodes itself.
START_ALTITUDE_M = 1000.0
#: Radius of the non-rotating spherical planet the aircraft carries. Much larger than Earth, so
#: that over a 100 m manoeuvre gravity is constant and the ground flat to well below a millimetre.
PLANET_RADIUS_M = 6.371e8
