"""Sweep throughput on this machine: trials per hour with 1 and 2 concurrent trials, and the cost
of starting Ray.

The trials are fixed and small: preset E (climb) for --steps steps each (default 20,000), the
published settings, different seeds. With one CPU given to Ray, --trials trials run one after
another; with two, twice as many run two at a time. Each measurement starts Ray first (timed on
its own), then times the sweep alone, from the command to the last trial's results. Prints one
JSON object; run it alone on the machine (other work skews it, and the report should say what
else ran):

    flock /work/locks/train2.lock python tools/bench_sweep.py [--steps 20000] [--trials 2]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from jsbsim_mxs.usage import run_tool

SWEEP = """
description = "bench: preset E, {steps} steps, fixed settings"
presets = ["E"]
seeds = {seeds}

[set]
"train.timesteps" = {steps}
"""


def ray_startup(cpus: int, repeats: int = 3) -> list[float]:
    """Seconds for ray.init on ``cpus`` CPUs (a fresh local Ray each time)."""
    import ray

    from jsbsim_mxs.tune.sweep_run import start_ray

    times = []
    for _ in range(repeats):
        times.append(start_ray(cpus=cpus))
        ray.shutdown()
    return times


def throughput(cpus: int, n_trials: int, steps: int, folder: Path) -> dict[str, float]:
    """Run ``n_trials`` trials on a local Ray of ``cpus`` CPUs; time the sweep alone."""
    import ray

    from jsbsim_mxs.tune.sweep import load_sweep
    from jsbsim_mxs.tune.sweep_run import run_sweep, start_ray

    path = folder / f"bench{cpus}.toml"
    path.write_text(SWEEP.format(steps=steps, seeds=list(range(n_trials))))
    startup = start_ray(cpus=cpus)
    try:
        t0 = time.perf_counter()
        code = run_sweep(load_sweep(path), folder / f"out{cpus}")
        wall = time.perf_counter() - t0
    finally:
        ray.shutdown()
    if code != 0:
        raise SystemExit(f"bench sweep on {cpus} CPU(s) failed with exit code {code}")
    rates = []
    for meta in (folder / f"out{cpus}" / "trials").glob("*/metadata.json"):
        rates.append(json.loads(meta.read_text())["steps_per_s"])
    return {"cpus": cpus, "trials": n_trials, "wall_s": round(wall, 1),
            "ray_start_s": round(startup, 2),
            "trials_per_hour": round(3600 * n_trials / wall, 1),
            "mean_trainer_steps_per_s": round(sum(rates) / len(rates), 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20_000, help="timesteps per trial (20000)")
    ap.add_argument("--trials", type=int, default=2,
                    help="trials with one CPU (twice as many with two; default 2)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        folder = Path(tmp)
        startup = ray_startup(cpus=2)
        one = throughput(1, args.trials, args.steps, folder)
        two = throughput(2, 2 * args.trials, args.steps, folder)
    result = {
        "steps_per_trial": args.steps, "machine_cpus": os.cpu_count(),
        "load_average_at_end": [round(x, 2) for x in os.getloadavg()],
        "ray_startup_s": [round(t, 2) for t in startup],
        "one_concurrent": one, "two_concurrent": two,
        "speedup_2_vs_1": round(two["trials_per_hour"] / one["trials_per_hour"], 2),
    }
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
