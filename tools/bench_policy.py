"""Cost of one controller action, on one observation (the on-board case), per exported form.

For the published network (2x64, run E's 7-state) and runs F/G's (3x64, 7-state + one-hot),
exports a PPO policy of that shape (untrained, unless --run gives a trained run: the cost does
not depend on the weights) and times, per call on a single observation:
SB3 `predict` (torch, one thread), the numpy runtime, onnxruntime (one thread), the C code
through ctypes, and the C code in a native loop (`cc -O2`, no Python: the on-board cost), both
`mxs_policy_act` and the whole `mxs_controller_step`. Times are process CPU time, so that on a
shared machine the waits for a core are left out (caches shared with other work still slow
it). Prints a table (or --json) with the minimum and the median of --repeats rounds of --calls
calls each, the weights' bytes and the compiled object's size, and the load average before and
after.

    python tools/bench_policy.py [--calls 1000] [--repeats 30] [--run E=runs/E --run G=runs/G]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from jsbsim_mxs.usage import run_tool

NETWORKS = {"E": "2x64 (published, run E)", "G": "3x64 (runs F/G)"}

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "mxs_policy.h"

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);  /* CPU time: waits for a core left out */
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

/* Rounds of `calls` calls; prints the microseconds per call of each round, network alone and
 * the whole controller step, one round per line. */
int main(int argc, char **argv)
{
    long calls = argc > 1 ? atol(argv[1]) : 20000;
    int rounds = argc > 2 ? atoi(argv[2]) : 15;
    float obs[MXS_POLICY_N_OBS] = {0}, action[MXS_POLICY_N_ACT];
    volatile float sink = 0.0f;
    mxs_controller c;
    mxs_controller_reset(&c, 0.0);
    for (int r = 0; r < rounds; ++r) {
        double t0 = now();
        for (long i = 0; i < calls; ++i) {
            obs[i % MXS_POLICY_N_OBS] = (float)(i % 97) * 0.1f;  /* a new observation */
            mxs_policy_act(obs, action);
            sink += action[0];
        }
        double t1 = now();
        for (long i = 0; i < calls; ++i) {
            obs[i % MXS_POLICY_N_OBS] = (float)(i % 89) * 0.1f;
            mxs_controller_step(&c, obs);
        }
        double t2 = now();
        printf("%.6f %.6f\n", 1e6 * (t1 - t0) / calls, 1e6 * (t2 - t1) / calls);
    }
    return sink + (float)c.elevator == 12345.0f;
}
"""


def _untrained_run(preset: str, folder: Path) -> Path:
    """A run folder holding an untrained PPO of the preset's shape."""
    from stable_baselines3 import PPO

    from jsbsim_mxs.aero.fits import load_fits
    from jsbsim_mxs.envs.env import MXSEnv
    from jsbsim_mxs.training.config import load_preset

    cfg = load_preset(preset)
    run = folder / preset
    run.mkdir()
    (run / "config.toml").write_text(cfg.to_toml())
    (run / "metadata.json").write_text(json.dumps({
        "seed": 0, "timesteps_done": 0, "fits_sha256": load_fits().sha256, "git_commit": None,
        "note": "untrained, made by tools/bench_policy.py"}))
    PPO("MlpPolicy", MXSEnv(**cfg.env_kwargs()), seed=0, device="cpu",
        **cfg.ppo_kwargs()).save(run / "model.zip")
    return run


def _time(fn, observations: np.ndarray, calls: int, repeats: int) -> tuple[float, float]:
    """(min, median) CPU µs per call of fn(obs) over `repeats` rounds of `calls` single
    observations. CPU time (of the process, all its threads), not wall time: on a shared
    machine the time spent waiting for a core is not the controller's cost."""
    n = len(observations)
    for i in range(min(calls, 200)):  # warm up
        fn(observations[i % n])
    rounds = []
    for _ in range(repeats):
        t0 = time.process_time_ns()
        for i in range(calls):
            fn(observations[i % n])
        rounds.append((time.process_time_ns() - t0) / calls * 1e-3)
    return min(rounds), statistics.median(rounds)


def _native(folder: Path, tmp: Path, calls: int, repeats: int):
    (tmp / "harness.c").write_text(HARNESS)
    exe = tmp / f"harness_{folder.name}"
    subprocess.run(["cc", "-O2", "-std=c99", "-I", str(folder), "-o", str(exe),
                    str(tmp / "harness.c"), str(folder / "mxs_policy.c"), "-lm"], check=True)
    obj = tmp / f"mxs_policy_{folder.name}.o"
    subprocess.run(["cc", "-O2", "-std=c99", "-c", "-o", str(obj), str(folder / "mxs_policy.c")],
                   check=True)
    # size(1) Berkeley format: text data bss dec hex filename
    text, data, *_ = subprocess.run(["size", str(obj)], check=True, capture_output=True,
                                    text=True).stdout.splitlines()[1].split()
    lines = subprocess.run([str(exe), str(calls * 4), str(repeats)], check=True,
                           capture_output=True, text=True).stdout.split("\n")
    act, step = zip(*(map(float, line.split()) for line in lines if line.strip()), strict=True)
    return ((min(act), statistics.median(act)), (min(step), statistics.median(step)),
            int(text) + int(data))


def bench(runs: dict[str, Path | None], calls: int, repeats: int) -> dict:
    import torch

    from jsbsim_mxs.deploy.export import export_run, observation_layout, random_observations
    from jsbsim_mxs.evaluation.evaluate import load_model
    from jsbsim_mxs.policy import load_policy
    from jsbsim_mxs.training.train import load_run_config

    torch.set_num_threads(1)
    result: dict = {"load_average_before": os.getloadavg(), "cpu": platform.processor() or
                    platform.machine(), "calls": calls, "repeats": repeats, "networks": {}}
    with tempfile.TemporaryDirectory(prefix="bench_policy_") as name:
        tmp = Path(name)
        for key, given in runs.items():
            run = given or _untrained_run(key, tmp)
            folder = tmp / f"export_{key}"
            export_run(run, folder)
            spec = json.loads((folder / "policy.json").read_text())
            obs = random_observations(observation_layout(load_run_config(run).env_kwargs()),
                                      1000, seed=0)
            model = load_model(run)
            forms = {"sb3_predict": lambda o, m=model: m.predict(o, deterministic=True)}
            for backend in ("numpy", "onnxruntime", "c"):
                forms[f"{backend}" if backend != "c" else "c_ctypes"] = load_policy(
                    folder, backend).act
            row = {form: [round(v, 2) for v in _time(fn, obs, calls, repeats)]
                   for form, fn in forms.items()}
            act, step, code = _native(folder, tmp, calls, repeats)
            row.update(c_native=[round(v, 3) for v in act],
                       c_native_controller_step=[round(v, 3) for v in step],
                       weights_bytes=spec["network"]["weights_bytes"],
                       object_bytes=code, layers=spec["network"]["layers"],
                       trained=given is not None, label=NETWORKS[key])
            result["networks"][key] = row
    result["load_average_after"] = os.getloadavg()
    return result


def _table(result: dict) -> str:
    cols = [("sb3_predict", "SB3 predict"), ("numpy", "numpy"), ("onnxruntime", "onnxruntime"),
            ("c_ctypes", "C via ctypes"), ("c_native", "C native"),
            ("c_native_controller_step", "C controller step")]
    width = [max(len(t) + 2, 19) for _, t in cols]
    lines = [f"CPU µs per action on one observation, min / median of {result['repeats']} "
             "rounds; the control period is 10,000 µs",
             f"{'network':26}" + "".join(f"{t:>{w}}" for (_, t), w in zip(cols, width,
                                                                          strict=True))
             + f"{'weights B':>11}{'object B':>10}"]
    for row in result["networks"].values():
        cells = [f"{row[k][0]:g} / {row[k][1]:g}" for k, _ in cols]
        lines.append(f"{row['label']:26}" + "".join(f"{c:>{w}}" for c, w in zip(cells, width,
                                                                                  strict=True))
                     + f"{row['weights_bytes']:>11}{row['object_bytes']:>10}")
    before = ", ".join(f"{v:.2f}" for v in result["load_average_before"])
    after = ", ".join(f"{v:.2f}" for v in result["load_average_after"])
    lines.append(f"load average (1, 5, 15 min) before {before}; after {after}")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=1000, help="calls per timing round (1000)")
    ap.add_argument("--repeats", type=int, default=30, help="timing rounds (30)")
    ap.add_argument("--run", action="append", default=[], metavar="E=RUN",
                    help="time a trained run instead of an untrained network (E or G)")
    ap.add_argument("--json", action="store_true", help="print JSON")
    args = ap.parse_args()
    runs: dict[str, Path | None] = dict.fromkeys(NETWORKS)
    for item in args.run:
        key, _, path = item.partition("=")
        if key not in NETWORKS or not path:
            ap.error(f"--run takes E=RUN or G=RUN, got {item!r}")
        runs[key] = Path(path)
    result = bench(runs, args.calls, args.repeats)
    print(json.dumps(result, indent=2) if args.json else _table(result))


if __name__ == "__main__":
    sys.exit(run_tool(main))
