"""Fly the 6-DoF roll with no agent: full right aileron for 1.05 s at the published trim.

Shows that the manoeuvre `roll` (jsbsim_mxs.envs.rewards_lateral) can be flown by the simplest
input, and how much height a roll costs without elevator work. Prints the result as JSON and
draws the flight (ground track, side view, angles, surfaces):

    python tools/roll_open_loop.py [--out docs/figures/lateral]   # -> roll_open_loop.png
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from jsbsim_mxs.envs.env6 import MXS6Env
from jsbsim_mxs.plots.plots3d import plot_flight_3d
from jsbsim_mxs.usage import run_tool

AILERON_STEPS = 105  # 1.05 s: one turn at the roll rate full aileron gives


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures/lateral"))
    args = ap.parse_args(argv)
    env = MXS6Env("roll")
    throttle = env._trim[2]
    env.reset(seed=0)
    fdm = env.sim.fdm
    cols = ("time", "x", "y", "z", "phi", "theta", "psi", "p", "r", "beta", "aileron", "rudder",
            "elevator")
    rec: dict[str, list[float]] = {c: [] for c in cols}
    total, n, done, info = 0.0, 0, False, {}
    while not done:
        aileron = math.radians(30.0) if n < AILERON_STEPS else 0.0
        _, reward, term, trunc, info = env.step(np.array([0.0, throttle, aileron, 0.0],
                                                          np.float32))
        n += 1
        total += reward
        done = term or trunc
        s = env.sim.state()
        values = {"time": env.sim.time, "x": s[0], "y": s[1], "z": s[2], "p": s[10],
                  "r": s[12], "beta": env.sim.beta, "aileron": info["aileron"],
                  "rudder": info["rudder"], "elevator": info["elevator"]}
        for angle in ("phi", "theta", "psi"):
            values[angle] = fdm[f"attitude/{angle}-rad"]
        for key in cols:
            rec[key].append(float(values[key]))
    result = {"end_reason": info["end_reason"], "success": bool(info["success"]),
              "terminal_reward": float(reward), "episode_reward": total, "steps": n,
              "lowest_m": max(rec["z"]), "turned_deg": math.degrees(info["terms"]["turned"])}
    args.out.mkdir(parents=True, exist_ok=True)
    plot_flight_3d(rec, args.out / "roll_open_loop.png",
                   f"Open-loop full aileron for 1.05 s: {result['end_reason']}, terminal reward "
                   f"{result['terminal_reward']:.1f}")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
