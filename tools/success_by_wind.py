"""Success of a trained run against the wind its episodes met: where in the wind it fails.

Flies RUN's deterministic policy (RUN@best: its best_model.zip) on EPISODES seeded episodes of
one level of the outdoor ladder (default `outdoor`; seeds from SEED, default 1000, so apart from
the ladder's own 0..49) and records, per episode, the north wind at the aircraft averaged over
its last second (JSBSim's total wind: steady + gust + turbulence; north > 0 is a tailwind).
Prints success by 1 m/s bin of that wind, and the failures' end speed and pitch. For a manoeuvre
judged at its end (the hover at 2.5 s), the wind of the last second is what the test met.
Usage: python tools/success_by_wind.py RUN[@best] [--level outdoor] [--episodes 200] [--seed 1000]
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
from pathlib import Path

import numpy as np

from jsbsim_mxs.evaluation import robustness
from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy
from jsbsim_mxs.training import runs
from jsbsim_mxs.usage import run_tool


def fly(run: Path, model: str, level_name: str, episodes: int, seed: int) -> list[dict]:
    cfg = runs.load_config(run)
    levels = {lv.name: lv for lv in robustness.load_levels("outdoor")}
    if level_name not in levels:
        raise SystemExit(f"success_by_wind: no level {level_name!r} in the outdoor ladder; valid: "
                         f"{', '.join(levels)}")
    lv = levels[level_name]
    env = cfg.env_class()(**robustness.level_env_kwargs(cfg.env_kwargs(), lv))
    policy = DeterministicPolicy(runs.load_model(run, model))
    out = []
    for s in range(seed, seed + episodes):
        obs, info = env.reset(seed=s, options=robustness.reset_options(
            lv, env.manoeuvre_names[0], env.multi))
        north: list[float] = []
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.actions(obs[None])[0])
            north.append(info["wind"][0])
            done = terminated or truncated
        state = env.sim.state()
        out.append({"wind": float(np.mean(north[-100:])), "success": bool(info["success"]),
                    "speed": math.hypot(state[3], state[5]),
                    "pitch": math.degrees(info["pitch"]), "end": info["end_reason"]})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="a run folder; RUN@best flies its best_model.zip")
    ap.add_argument("--level", default="outdoor")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--seed", type=int, default=1000)
    a = ap.parse_args()
    if a.episodes < 1:
        raise SystemExit(f"success_by_wind: --episodes must be at least 1, got {a.episodes}")
    try:
        path, best = runs.parse_run_spec(a.run)
        rows = fly(path, runs.BEST_MODEL if best else runs.MODEL, a.level, a.episodes, a.seed)
    except runs.RunError as exc:
        raise SystemExit(f"success_by_wind: {exc}") from None
    wind = np.array([r["wind"] for r in rows])
    ok = np.array([r["success"] for r in rows])
    print(f"{a.run} on {a.level!r}, {len(rows)} episodes from seed {a.seed}: "
          f"{ok.mean():.1%} succeed")
    print("north wind over the last second (m/s)  episodes  success")
    edges = [-np.inf, -4, -3, -2, -1, 0, 1, 2, 3, 4, np.inf]
    for lo, hi in itertools.pairwise(edges):
        m = (wind >= lo) & (wind < hi)
        if m.any():
            label = (f"below {hi:g}" if lo == -np.inf else f"{lo:g} or more" if hi == np.inf
                     else f"{lo:g} .. {hi:g}")
            print(f"  {label:<36} {m.sum():8d}  {ok[m].mean():6.0%}")
    fails = [r for r in rows if not r["success"]]
    if fails:
        pitch = [r["pitch"] for r in fails]
        print(f"failures: median end speed {np.median([r['speed'] for r in fails]):.2f} m/s, "
              f"end pitch {min(pitch):.0f}..{max(pitch):.0f} deg")


if __name__ == "__main__":
    sys.exit(run_tool(main))
