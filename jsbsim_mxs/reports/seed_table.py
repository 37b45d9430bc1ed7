"""One table of a run's seeds for docs/RESULTS.md: how each trained, how its evaluation flew.

Reads each run folder's metadata.json and eval/summary.json (run `jsbsim-mxs evaluate RUN`
first; a run without eval/summary.json is evaluated here), prints a markdown table (per seed and
manoeuvre: steps, wall time, steps/s, success, terminal and episode reward, end reason and
episode length, then the median over seeds; with --sampled N also the successes in N episodes
from the published start flown with sampled actions, as in training, torch seeded with 0) and
copies the best seed's evaluation figures to
docs/figures/NAME_*.png. With --results the table replaces the part of that file between
`<!-- seeds:NAME begin (jsbsim-mxs results seed-table) -->` and `<!-- seeds:NAME end -->`. Usage:

    jsbsim-mxs results seed-table --name roll runs/roll/roll-s0 runs/roll/roll-s1 \\
        runs/roll/roll-s2 \\
        [--sampled 50] [--figures docs/figures] [--results docs/RESULTS.md]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import sys
from collections.abc import Callable
from pathlib import Path

from ..envs.episodes import evaluate_policy
from ..files import between_markers, write_atomic
from ..training import runs


def _sampled(run: Path, episodes: int) -> dict[str, int]:
    """Successes per manoeuvre in `episodes` episodes flown with sampled actions."""
    import torch  # heavy


    torch.manual_seed(0)
    model = runs.load_model(run)
    result = evaluate_policy(model, runs.load_config(run).make_env(), episodes=episodes, seed=0,
                             deterministic=False)
    return {m: round(r["success_rate"] * episodes) for m, r in result.items() if m != "all"}


def _load(run: Path, sampled: int, cli: Callable[[list[str]], int]) -> dict:
    summary = run / "eval" / "summary.json"
    if not summary.is_file() and cli(["evaluate", str(run)]) != 0:
        raise SystemExit(f"seed_table: {run}: evaluate failed")
    return {"run": run, "meta": json.loads((run / "metadata.json").read_text()),
            "summary": json.loads(summary.read_text()),
            "sampled": _sampled(run, sampled) if sampled else {}}


def render(name: str, entries: list[dict], figures: Path | None, sampled: int = 0) -> str:
    extra = f" successes in {sampled} sampled |" if sampled else ""
    lines = ["| seed | steps | wall time | steps/s | manoeuvre | success | terminal reward | "
             f"episode reward | end (steps) |{extra}", "| --- | --- | --- | --- | --- | --- | --- "
             f"| --- | --- |{' --- |' if sampled else ''}"]
    for e in sorted(entries, key=lambda e: e["meta"]["seed"]):
        m = e["meta"]
        for manoeuvre, r in e["summary"]["manoeuvres"].items():
            s = r["first_episode"]
            lines.append(f"| {m['seed']} | {m['timesteps_done']:,} | {m['wall_time_s'] / 60:.1f}"
                         f" min | {m['steps_per_s']:.0f} | {manoeuvre} | "
                         f"{'yes' if s['success'] else 'no'} | {s['terminal_reward']:.3f} | "
                         f"{s['episode_reward']:.3f} | {s['end_reason']} ({s['steps']}) |"
                         + (f" {e['sampled'][manoeuvre]} |" if sampled else ""))
    for manoeuvre in entries[0]["summary"]["manoeuvres"]:
        firsts = [e["summary"]["manoeuvres"][manoeuvre]["first_episode"] for e in entries]
        wins = sum(bool(s["success"]) for s in firsts)
        lines.append(
            f"| median of {len(entries)} | | "
            f"{statistics.median(e['meta']['wall_time_s'] for e in entries) / 60:.1f} min | "
            f"{statistics.median(e['meta']['steps_per_s'] for e in entries):.0f} | {manoeuvre} "
            f"| {wins} of {len(entries)} | "
            f"{statistics.median(s['terminal_reward'] for s in firsts):.3f} | "
            f"{statistics.median(s['episode_reward'] for s in firsts):.3f} | |"
            + (f" {statistics.median(e['sampled'][manoeuvre] for e in entries):g} |"
               if sampled else ""))
    best = max(entries, key=lambda e: sum(r["first_episode"]["terminal_reward"] for r in
                                          e["summary"]["manoeuvres"].values()))
    lines += ["", f"Best seed: {best['meta']['seed']}; its evaluation flight:", ""]
    for png in sorted((best["run"] / "eval").glob("*.png")):
        if figures is not None:
            target = figures / f"{name}_{png.name}"
            shutil.copyfile(png, target)
            lines.append(f"![{name} {png.stem}](figures/{target.name})")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None, prog: str | None = None,
         cli: Callable[[list[str]], int] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("--name", required=True, help="section and figure prefix, e.g. roll")
    ap.add_argument("runs", nargs="+", type=Path, help="run folders, one per seed")
    ap.add_argument("--sampled", type=int, default=0, metavar="N",
                    help="also fly N episodes with sampled actions and count the successes")
    ap.add_argument("--figures", type=Path, default=Path("docs/figures"))
    ap.add_argument("--results", type=Path, help="RESULTS.md to write the table into")
    args = ap.parse_args(argv)
    for run in args.runs:
        if not (run / "model.zip").is_file():
            ap.error(f"{run}: not a finished run (no model.zip)")
    begin = f"<!-- seeds:{args.name} begin (jsbsim-mxs results seed-table) -->"
    end = f"<!-- seeds:{args.name} end -->"
    if args.results:  # checked before any flying or copying
        parts = between_markers(args.results.read_text(), begin, end)
        if parts is None:
            print(f"seed_table: {args.results}: add the markers {begin} and {end} first",
                  file=sys.stderr)
            return 2
    args.figures.mkdir(parents=True, exist_ok=True)
    table = render(args.name, [_load(r, args.sampled, cli) for r in args.runs], args.figures,
                   args.sampled)
    print(table)
    if args.results:
        write_atomic(args.results, f"{parts[0]}\n{table}{parts[1]}")
        print(f"wrote {args.results}")
    return 0

