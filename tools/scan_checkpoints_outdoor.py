"""Fly every checkpoint of a run at ladder levels on held-out seeds: is there a checkpoint, of
those a training saved, that holds up outdoors?

For each checkpoint (and best_model.zip), the deterministic policy flies N seeded episodes
(seeds from --seed, 1000 by default: apart from the ladder's 0..49, so a checkpoint picked here
is judged on other flights) at each named level of the outdoor ladder, and one line per
checkpoint is printed: its success rate and median terminal reward at each level (with `calm`
among the levels, the calm half of the bar too). Usage:

    python tools/scan_checkpoints_outdoor.py runs/C-robust-s0 [--episodes 20] [--stride 1]
        [--levels "turbulence moderate,outdoor"]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

from jsbsim_mxs.evaluation import robustness as rb
from jsbsim_mxs.evaluation.lockstep import DeterministicPolicy
from jsbsim_mxs.training import runs
from jsbsim_mxs.usage import run_tool


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1000)
    ap.add_argument("--stride", type=int, default=1, help="every Nth checkpoint (1)")
    ap.add_argument("--levels", default="turbulence moderate,outdoor")
    args = ap.parse_args()
    run = Path(args.run)
    try:
        cfg = runs.load_config(run)
        ladder = {lv.name: lv for lv in rb.load_levels(rb.LADDER_FILES["outdoor"])}
        levels = [ladder[name] for name in args.levels.split(",")]
    except (runs.RunError, rb.LadderError, KeyError) as exc:
        print(f"scan_checkpoints_outdoor: error: {exc}", file=sys.stderr)
        return 2
    kwargs, env_class = cfg.env_kwargs(), cfg.env_class()
    envs = {lv.name: [env_class(**rb.level_env_kwargs(kwargs, lv)) for _ in range(args.episodes)]
            for lv in levels}
    seeds = list(range(args.seed, args.seed + args.episodes))
    number = lambda p: int(re.findall(r"\d+", p.name)[0])  # noqa: E731
    checkpoints = sorted((run / "checkpoints").glob("ckpt_*_steps.zip"), key=number)
    for path in [*checkpoints[::args.stride], run / runs.BEST_MODEL]:
        policy = DeterministicPolicy(runs.load_model(run, str(path.relative_to(run))))
        rates = {}
        for lv in levels:
            first = envs[lv.name][0]
            options = rb.reset_options(lv, first.manoeuvre_names[0], first.multi)
            flown = rb.fly_lockstep(policy, envs[lv.name], seeds, options)
            rates[lv.name] = {"success": sum(r[0] for r in flown) / len(flown),
                              "median_reward": round(float(np.median([r[1] for r in flown])), 3)}
        print(path.name, json.dumps(rates), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
