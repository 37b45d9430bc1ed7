"""Time to success: the training wall time from a run's start to its first deterministic
evaluation (during training) that passes the success test, per run and median over runs.

    jsbsim-mxs results time-to-success RUN [RUN ...] [--json]

An evaluation passes when every episode of every manoeuvre it flew succeeded (success rate 1 in
each manoeuvre's row of evaluations.csv). The time is the run's training wall time when that
evaluation finished (evaluations.csv's wall_time_s, every session counted), and its CPU time
(cpu_time_s: what the training process itself used, the steadier number when other processes
share the core). Runs trained before those columns existed get the wall time interpolated from
metadata.json's sessions (steps and wall time of each), marked "≈", and no CPU time. A run
that never passed counts as not reached; the median over runs is over all of them (not reached
sorts last), so it exists only when at least half the runs passed.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from ..envs.episodes import all_succeeded
from ..training import runs


def _session_wall(meta: dict[str, Any], steps: int) -> float | None:
    """Training wall time at `steps`, interpolated within the session that trained them."""
    before = 0.0
    for s in meta.get("sessions") or []:
        lo, hi = int(s.get("from_steps", 0)), int(s.get("to_steps", 0))
        wall = float(s.get("wall_time_s", 0.0))
        if lo <= steps <= hi and hi > lo:
            return before + wall * (steps - lo) / (hi - lo)
        before += wall
    done, wall = meta.get("timesteps_done"), meta.get("wall_time_s")
    if done and wall:
        return float(wall) * steps / float(done)
    return None


def time_to_success(run: Path) -> dict[str, Any]:
    """The run's first passing evaluation: steps, wall time (s), whether that time was
    interpolated, how many evaluations came before; `steps` None if none passed."""
    run = Path(run)
    runs.require_run(run)
    meta = runs.read_metadata(run)
    evals: dict[int, list[dict[str, str]]] = {}
    try:
        for row in runs.read_evaluations(run):
            if row.get("manoeuvre") != "all":
                float(row["success_rate"])
                evals.setdefault(int(row["timesteps"]), []).append(row)
    except (KeyError, ValueError, TypeError) as exc:
        raise runs.RunError(f"{run / runs.EVALUATIONS}: a row without a readable "
                            f"timesteps/success_rate ({type(exc).__name__}: {exc})") from None
    out: dict[str, Any] = {"run": str(run), "steps": None, "wall_time_s": None,
                           "cpu_time_s": None, "estimated": False, "evaluations": len(evals)}
    for i, steps in enumerate(sorted(evals)):
        rows = evals[steps]
        if all_succeeded({r["manoeuvre"]: r for r in rows}):
            wall = rows[-1].get("wall_time_s") or ""
            cpu = rows[-1].get("cpu_time_s") or ""
            out.update(steps=steps, evaluations_before=i, cpu_time_s=float(cpu) if cpu else None)
            if wall:
                out["wall_time_s"] = float(wall)
            else:
                out.update(wall_time_s=_session_wall(meta, steps), estimated=True)
            break
    return out


def median_time(results: list[dict[str, Any]], key: str = "wall_time_s") -> float | None:
    """Median time (`key`) over runs, a run that never passed counting as longer than any; None
    when that median is a run that never passed, or a passed run lacks the time."""
    if any(r["steps"] is not None and r.get(key) is None for r in results):
        return None
    times = sorted((r[key] if r["steps"] is not None else float("inf")) for r in results)
    if not times:
        return None
    n = len(times)
    mid = times[n // 2] if n % 2 else (times[n // 2 - 1] + times[n // 2]) / 2
    return None if mid == float("inf") else mid


def _fmt(seconds: float | None, estimated: bool = False) -> str:
    if seconds is None:
        return "-"
    text = f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.1f} min"
    return ("≈" if estimated else "") + text


def table(results: list[dict[str, Any]]) -> str:
    """Markdown: one row per run, then the median."""
    lines = ["| run | first success at | time to success | CPU time to success | "
             "evaluations before |", "| --- | --- | --- | --- | --- |"]
    for r in results:
        if r["steps"] is None:
            lines.append(f"| {Path(r['run']).name} | not reached ({r['evaluations']} "
                         "evaluations) | - | - | - |")
        else:
            lines.append(f"| {Path(r['run']).name} | {r['steps']:,} steps | "
                         f"{_fmt(r['wall_time_s'], r['estimated'])} | {_fmt(r['cpu_time_s'])} | "
                         f"{r['evaluations_before']} |")
    passed = sum(r["steps"] is not None for r in results)
    est = any(r["estimated"] for r in results if r["steps"] is not None)
    lines.append(f"| median of {len(results)} ({passed} reached) | | "
                 f"{_fmt(median_time(results), est)} | "
                 f"{_fmt(median_time(results, 'cpu_time_s'))} | |")
    return "\n".join(lines)


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", type=Path, help="run folders")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = ap.parse_args(argv)
    try:
        results = [time_to_success(run) for run in args.runs]
    except runs.RunError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps({"runs": results, "median_wall_time_s": median_time(results),
                          "median_cpu_time_s": median_time(results, "cpu_time_s")}, indent=2))
    else:
        print(table(results))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
