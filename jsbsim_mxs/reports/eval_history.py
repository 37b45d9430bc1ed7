"""Summarise the evaluations during training of runs (trial folders) manoeuvre by manoeuvre.

For each run folder and demanded manoeuvre: how many evaluations, in how many it succeeded, the
first and last step it did, its best terminal reward; and in how many evaluations every
manoeuvre succeeded at once (what a best model of a run flying several needs). Reads
evaluations.csv (an evaluation repeated by a resumed session counts once, its latest row).

    jsbsim-mxs results eval-history SWEEP/trials/F-*-s0 SWEEP/trials/F-*-s1
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path


def history(run: Path) -> dict[int, dict[str, tuple[float, float]]]:
    """steps -> manoeuvre -> (success rate, terminal reward mean), one row per evaluation."""
    path = run / "evaluations.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no evaluations.csv (not a run folder, or not evaluated)")
    out: dict[int, dict[str, tuple[float, float]]] = {}
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            if row["manoeuvre"] == "all":
                continue
            out.setdefault(int(row["timesteps"]), {})[row["manoeuvre"]] = (
                float(row["success_rate"]), float(row["terminal_reward_mean"]))
    return out


def rows(run: Path) -> list[list[str]]:
    evals = history(run)
    names = sorted({m for per in evals.values() for m in per})
    both = sum(all(per.get(m, (0.0, 0.0))[0] > 0 for m in names) for per in evals.values())
    table = []
    for m in names:
        seen = [(steps, per[m]) for steps, per in sorted(evals.items()) if m in per]
        won = [steps for steps, (rate, _) in seen if rate > 0]
        table.append([run.name, m, str(len(seen)), str(len(won)),
                      f"{won[0]:,}" if won else "-", f"{won[-1]:,}" if won else "-",
                      f"{max(r for _, (_, r) in seen):.1f}", str(both) if len(names) > 1 else "",
                      f"{max(evals):,}"])
    return table


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="run (trial) folders")
    args = parser.parse_args(argv)
    head = ["run", "manoeuvre", "evaluations", "succeeded", "first", "last", "best reward",
            "all at once", "steps"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for run in args.runs:
        try:
            lines += ["| " + " | ".join(r) + " |" for r in rows(run)]
        except (FileNotFoundError, KeyError, ValueError) as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
    print("\n".join(lines))
    return 0

