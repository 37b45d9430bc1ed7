"""Fly every checkpoint of a run: would keeping the best of them have made it succeed?

Each checkpoint in RUN/checkpoints/ (and model.zip, and best_model.zip when there is one) is
flown once per manoeuvre, deterministically, from the run's own start with seed 0 (the "Success"
test of docs/MANOEUVRES.md, as `jsbsim-mxs evaluate` flies it), and one line per model is printed:
steps, then per manoeuvre success (OK or --), terminal reward and end reason; last, how many
checkpoints succeeded in every manoeuvre. It reads the run folders and writes nothing. Usage:

    jsbsim-mxs results scan-checkpoints runs/paper/G-s0 runs/paper/G-s1 [--csv scan.csv]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from ..envs.episodes import evaluate_policy
from ..training import runs
from ..training.config import ConfigError


def fail(msg: str) -> None:
    print(f"scan_checkpoints: {msg}", file=sys.stderr)
    raise SystemExit(2)


def models(run: Path) -> list[tuple[str, str]]:
    """(label, file name inside the run) of every model to fly, checkpoints first by steps."""
    out = [(str(steps), str(path.relative_to(run))) for steps, path in runs.list_checkpoints(run)]
    for name in (runs.MODEL, runs.BEST_MODEL):
        if (run / name).is_file():
            out.append((name.removesuffix(".zip"), name))
    return out


def scan(run: Path) -> list[dict[str, object]]:
    cfg = runs.load_config(run)
    rows = []
    for label, name in models(run):
        result = evaluate_policy(runs.load_model(run, name), cfg.make_env(), episodes=1, seed=0)
        for manoeuvre, r in result.items():
            if manoeuvre == "all":
                continue
            rows.append({"run": run.name, "model": label, "manoeuvre": manoeuvre,
                         "success": int(r["success_rate"] == 1.0),
                         "terminal_reward": r["terminal_reward_mean"],
                         "end_reason": next(iter(r["end_reasons"]))})
    return rows


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders with checkpoints/")
    ap.add_argument("--csv", type=Path, help="also write every flight to this CSV (new file)")
    args = ap.parse_args(argv)
    if args.csv is not None and args.csv.exists():
        fail(f"{args.csv}: already exists; give a new file")
    for run in args.runs:
        if not runs.is_run(run):
            fail(f"{run}: not a run folder (no config.toml and metadata.json)")
        if not runs.list_checkpoints(run):
            fail(f"{run}: no checkpoints in {run / runs.CHECKPOINTS}")
    every = []
    for run in args.runs:
        try:
            rows = scan(run)
        except (runs.RunError, ConfigError) as exc:
            fail(str(exc))
        every += rows
        by_model: dict[str, list[dict[str, object]]] = {}
        for r in rows:
            by_model.setdefault(str(r["model"]), []).append(r)
        wins = 0
        for label, flights in by_model.items():
            cells = " | ".join(f"{r['manoeuvre']}: {'OK' if r['success'] else '--'} "
                               f"{r['terminal_reward']:9.3f} {r['end_reason']}" for r in flights)
            print(f"{run.name} {label:>10} | {cells}")
            wins += label.isdigit() and all(r["success"] for r in flights)
        n = sum(label.isdigit() for label in by_model)
        print(f"{run.name}: {wins} of {n} checkpoints succeed in every manoeuvre")
    if args.csv is not None:
        with args.csv.open("x", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(every[0]))
            w.writeheader()
            w.writerows(every)
    return 0

