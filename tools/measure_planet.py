"""Measure how flat and uniform the aircraft's planet is over a manoeuvre-sized box.

Reads JSBSim's gravity at the start and 50 m above and below it, and the height change of a
point 100 m away along the ground (the planet's curvature). Usage: python tools/measure_planet.py
"""

from __future__ import annotations

import sys

from jsbsim_mxs.aero import physics
from jsbsim_mxs.flight.sim import FT, Simulator, Start
from jsbsim_mxs.usage import run_tool


def main() -> None:
    sim = Simulator()
    g = {}
    for dz in (-50.0, 0.0, 50.0):
        sim.h0_ft = (physics.START_ALTITUDE_M - dz) / FT
        sim.reset(Start(15.0, 0.0, 0.0))
        g[dz] = sim.fdm["accelerations/gravity-ft_sec2"] * FT
    print(f"gravity at the start {g[0.0]:.8f} m/s2; 50 m above {g[-50.0]:.8f}, "
          f"50 m below {g[50.0]:.8f}; relative spread {(g[50.0] - g[-50.0]) / g[0.0]:.2e}")
    drop = 100.0**2 / (2 * physics.PLANET_RADIUS_M)
    print(f"curvature: the ground 100 m away lies {drop * 1000:.4f} mm below the tangent plane")


if __name__ == "__main__":
    sys.exit(run_tool(main))
