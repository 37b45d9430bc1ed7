"""Train the paper's runs A-G with their published budgets, several seeds, N at a time.

Each run goes to runs/paper/<RUN>-s<SEED> through the real CLI (`jsbsim-mxs train`), so it has
the full run folder and its evaluation. Finished runs are skipped and interrupted ones resumed,
so the script can simply be started again. Usage:

    jsbsim-mxs results reproduce [--runs CFGADBE] [--seeds 0 1 2] [--jobs 2] [--out runs/paper]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

# Longest first, so two queues finish close together.
ORDER = "CFGABDE"


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default=ORDER, help="which runs, e.g. CFG (default all)")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--jobs", type=int, default=2, help="runs at once (one per core)")
    ap.add_argument("--out", default="runs/paper")
    args = ap.parse_args(argv)
    todo = [(r, s) for s in args.seeds for r in ORDER if r in args.runs.upper()]
    running: list[tuple[str, subprocess.Popen]] = []
    log_dir = Path(args.out)
    log_dir.mkdir(parents=True, exist_ok=True)
    while todo or running:
        while todo and len(running) < args.jobs:
            run, seed = todo.pop(0)
            folder = log_dir / f"{run}-s{seed}"
            if (folder / "model.zip").is_file() and (folder / "eval" / "summary.json").is_file():
                print(f"skip {folder}: done", flush=True)
                continue
            cmd = [sys.executable, "-m", "jsbsim_mxs.cli", "train", "--no-progress"]
            if (folder / "model.zip").is_file():  # trained, its evaluation missing
                cmd = [sys.executable, "-m", "jsbsim_mxs.cli", "evaluate", str(folder)]
            elif (folder / "checkpoints").is_dir() and any((folder / "checkpoints").iterdir()):
                cmd += ["--resume", str(folder)]
            else:
                cmd += ["--preset", run, "--seed", str(seed), "--out", str(folder)]
            log = open(log_dir / f"{run}-s{seed}.log", "w")  # noqa: SIM115 - closed with the job
            print(f"{time.strftime('%H:%M:%S')} start {' '.join(cmd[2:])}", flush=True)
            running.append((f"{run}-s{seed}", subprocess.Popen(cmd, stdout=log, stderr=log)))
        time.sleep(5)
        for name, proc in list(running):
            if proc.poll() is not None:
                print(f"{time.strftime('%H:%M:%S')} end {name}: exit {proc.returncode}",
                      flush=True)
                running.remove((name, proc))
    return 0

