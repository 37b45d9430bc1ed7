"""Can the MXS2 perch at all? A cross-entropy search over open-loop control profiles.

Flies the perch manoeuvre of examples/perch.py (its defaults, the published 15 m/s start) with
piecewise-constant elevator rate and throttle (``--segments`` pieces of 0.4 s) and searches the
profiles for the best *margin* to the success test: the largest of d / radius, V / max_speed and
(when the pitch is outside its window) 1 + the excess over 45 deg, minimised over the flight
before it leaves the space. A margin <= 1 meets the test; the flight is then replayed through
the environment, whose ``info["success"]`` must agree. Deterministic (``--seed``). Usage:

    python tools/perch_feasibility.py [--seed 0] [--iterations 30] [--population 40]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.usage import run_tool

PERCH = f"{Path(__file__).resolve().parent.parent / 'examples' / 'perch.py'}:Perch"


def margin(env: MXSEnv, profile: np.ndarray, segments: int,
           ) -> tuple[float, dict[str, float], bool]:
    """Best margin over one flight, the state where it was reached, and the env's verdict."""
    perch = env.rewards["perch"]
    lo, hi = math.radians(perch.min_pitch_deg), math.radians(perch.max_pitch_deg)
    rates = np.clip(profile[:segments], -1.0, 1.0) * math.radians(60.0)
    throttles = np.clip(profile[segments:], 0.0, 1.0)
    env.reset(seed=0)
    best, where, success = math.inf, {}, False
    for i in range(segments * 40):
        k = i // 40
        _, _, term, trunc, info = env.step(np.array([rates[k], throttles[k]], np.float32))
        s = env.sim.state()
        d = math.hypot(s[0] - perch.ahead, s[2] - perch.below)
        v = math.sqrt(s[3] ** 2 + s[4] ** 2 + s[5] ** 2)
        theta = info["pitch"]
        excess = max(lo - theta, theta - hi, 0.0)
        m = max(d / perch.radius, v / perch.max_speed,
                1.0 + excess / math.radians(45.0) if excess > 0 else 0.0)
        if info["end_reason"] not in (None, "perched"):
            break  # left the space: nothing after this counts
        if m < best:
            best = m
            where = {"t": (i + 1) * 0.01, "x": s[0], "z": s[2], "speed": v,
                     "pitch_deg": math.degrees(theta), "distance": d}
        if term or trunc:
            success = bool(info["success"])
            break
    return best, where, success


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--iterations", type=int, default=30)
    ap.add_argument("--population", type=int, default=40)
    ap.add_argument("--segments", type=int, default=8)
    args = ap.parse_args()
    env = MXSEnv(manoeuvre=PERCH, max_steps=500)
    rng = np.random.default_rng(args.seed)
    k = args.segments
    mean = np.concatenate([np.zeros(k), np.full(k, 0.5)])
    std = np.concatenate([np.full(k, 0.6), np.full(k, 0.4)])
    best = (math.inf, {}, False, mean)
    for it in range(args.iterations):
        pop = mean + std * rng.standard_normal((args.population, 2 * k))
        scored = sorted(((*margin(env, p, k), p) for p in pop), key=lambda r: r[0])
        if scored[0][0] < best[0]:
            best = scored[0]
        elite = np.array([r[3] for r in scored[: max(2, args.population // 5)]])
        mean, std = elite.mean(axis=0), elite.std(axis=0) + 0.02
        print(f"iteration {it:2d}: best margin {scored[0][0]:.3f}", flush=True)
    m, where, success, _ = best
    print(f"best margin {m:.3f} ({'meets' if m <= 1 else 'misses'} the success test) at "
          + ", ".join(f"{key} {val:.2f}" for key, val in where.items())
          + f"; the env's success verdict for that flight: {success}")


if __name__ == "__main__":
    sys.exit(run_tool(main))
