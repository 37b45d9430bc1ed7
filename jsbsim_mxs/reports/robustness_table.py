"""Compare groups of runs over the robustness ladder: a markdown table and a figure for RESULTS.md.

Each group is a label and its run folders (one per seed; `RUN@best` for that run's
best_model.zip). Every run's robustness/robustness.json (with --best or @best,
robustness_best/: its best_model.zip, the controller of a recipe that keeps its best evaluated
model) is read; a run without one, or with one flown over other episodes, seed or
levels than asked, is flown first (`jsbsim-mxs robustness [--best]`). For each manoeuvre and
level the table gives, per group, the success rate and the median terminal reward, each the
median over the group's runs with the lowest and highest run in brackets; the figure
(docs/figures/robustness_<NAME>.png) shows the same with one dot per run. With --bar a second
table says which runs meet the robust recipes' bar (`robustness.ROBUST_BAR`). Usage:

    jsbsim-mxs results robustness-table --name descent \\
        --group nominal runs/paper/A-s0 runs/paper/A-s1 runs/paper/A-s2 \\
        --group randomised runs/wind/A-wind-s0 runs/wind/A-wind-s1 runs/wind/A-wind-s2 \\
        [--episodes 50] [--seed 0] [--ladder NAME|FILE] [--best] [--bar] \\
        [--figures docs/figures] \\
        [--results docs/RESULTS.md]

The table is printed; with --results it also replaces the part of that file between
`<!-- robustness:NAME begin (jsbsim-mxs results robustness-table) -->` and
`<!-- robustness:NAME end -->` (add the two markers where the table belongs).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import statistics
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ..evaluation import robustness
from ..files import between_markers, write_atomic
from ..flight.sim import FLIGHTS_REVISION
from ..plots.robustness_plots import plot_comparison
from ..training import runs as run_folders


class ToolError(Exception):
    pass


def _matches(result: Any, levels: tuple[robustness.Level, ...], episodes: int,
             seed: int) -> bool:
    try:
        # A ladder flown by an earlier simulator revision is stale: fly it again.
        return (isinstance(result, dict) and result.get("flights_revision") == FLIGHTS_REVISION
                and result["episodes"] == episodes and result["seeds"][0] == seed
                and [{k: v for k, v in lv.items() if k != "manoeuvres"}
                     for lv in result["levels"]] == [lv.to_json() for lv in levels])
    except (KeyError, TypeError, IndexError):
        return False


def load_or_fly(run: Path, levels: tuple[robustness.Level, ...], episodes: int, seed: int,
                levels_file: str | None, best: bool = False,
                cli: Callable[[list[str]], int] | None = None) -> dict[str, Any]:
    model = run_folders.BEST_MODEL if best else run_folders.MODEL
    path = run / robustness.out_dir(model) / "robustness.json"
    try:
        result = json.loads(path.read_text())
    except (OSError, ValueError):
        result = None
    if not _matches(result, levels, episodes, seed):
        print(f"flying the ladder for {run} ...", file=sys.stderr)
        args = ["robustness", str(run), "--episodes", str(episodes), "--seed", str(seed)]
        if levels_file:
            args += ["--levels", levels_file]
        if best:
            args.append("--best")
        with contextlib.redirect_stdout(sys.stderr):  # stdout carries the table only
            code = cli(args) if cli is not None else 2
        if code != 0:
            raise ToolError(f"{run}: `jsbsim-mxs robustness` failed (see above)")
        result = json.loads(path.read_text())
    return result


def _median_range(values: list[float], fmt: str) -> str:
    if not values:
        return "—"
    med = fmt.format(statistics.median(values))
    lo, hi = fmt.format(min(values)), fmt.format(max(values))
    return med if lo == hi else f"{med} [{lo}, {hi}]"


def table(groups: dict[str, list[dict[str, Any]]], episodes: int, figure: str) -> str:
    first = next(iter(groups.values()))[0]
    names = [lv["name"] for lv in first["levels"]]
    manoeuvres = list(dict.fromkeys(m for rs in groups.values() for r in rs
                                    for m in r["manoeuvres"]))
    who = ", ".join(f"{label}: {len(rs)} run{'s' * (len(rs) > 1)}"
                    for label, rs in groups.items())
    lines = [f"Over the robustness ladder, {episodes} seeded episodes per level and run ({who}). "
             "Each cell: the median over a group's runs, then [lowest, highest run] where they "
             "differ.",
             ""]
    for m in manoeuvres:
        head = ["level"] + [f"{label}: {col}" for label in groups
                            for col in ("success", "median reward")]
        lines += [f"**{m}**", "", "| " + " | ".join(head) + " |",
                  "| " + " | ".join(["---"] * len(head)) + " |"]
        for name in names:
            cells = [name]
            for rs in groups.values():
                stats = [lv["manoeuvres"][m] for r in rs for lv in r["levels"]
                         if lv["name"] == name and m in lv["manoeuvres"]]
                cells.append(_median_range([100 * s["success_rate"] for s in stats], "{:.0f}%"))
                cells.append(_median_range([s["terminal_reward"]["median"] for s in stats],
                                           "{:.2f}"))
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines.append(f"![Robustness: {' vs '.join(groups)}]({figure})")
    return "\n".join(lines) + "\n"


def bar_table(groups: dict[str, list[dict[str, Any]]], labels: dict[str, list[str]]) -> str:
    """Which runs meet the robust recipes' bar (robustness.ROBUST_BAR), and where the others
    fall short: one row per group and manoeuvre."""
    bar = ", ".join(f"{name} ≥ {least:.0%}" for name, least in robustness.ROBUST_BAR.items())
    lines = [f"The bar ({bar}; 50 seeded episodes per level): runs that meet it, and where "
             "the others fall short.", "", "| group | manoeuvre | runs meeting the bar | "
             "short of it |", "| --- | --- | --- | --- |"]
    for label, rs in groups.items():
        misses = [robustness.bar_misses(r) for r in rs]
        for m in dict.fromkeys(m for r in rs for m in r["manoeuvres"]):
            ok = sum(not miss.get(m) for miss in misses)
            short = "; ".join(f"{run}: {', '.join(miss[m])}"
                              for run, miss in zip(labels[label], misses, strict=True)
                              if miss.get(m)) or "—"
            lines.append(f"| {label} | {m} | {ok} of {len(rs)} | {short} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None, prog: str | None = None,
         cli: Callable[[list[str]], int] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("--name", required=True, help="figure name: robustness_NAME.png")
    ap.add_argument("--group", nargs="+", action="append", required=True,
                    metavar=("LABEL", "RUN"),
                    help="a label and its run folders (repeatable); RUN@best flies that run's "
                         "best_model.zip")
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--ladder", "--levels", dest="levels", metavar="NAME|FILE",
                    help="'default' (the built-in ladder), 'outdoor' or a ladder TOML")
    ap.add_argument("--best", action="store_true",
                    help="each run's best_model.zip (robustness_best/) instead of model.zip")
    ap.add_argument("--figures", default="docs/figures")
    ap.add_argument("--results", help="markdown file whose robustness:NAME markers get the table")
    ap.add_argument("--bar", action="store_true",
                    help="add which runs meet the robust recipes' bar (light turbulence >= 90%%, "
                         "moderate and outdoor >= 80%%): needs a ladder with those levels")
    args = ap.parse_args(argv)
    try:
        if not re.fullmatch(r"[A-Za-z0-9_-]+", args.name):
            raise ToolError(f"--name must be letters, digits, - or _, got {args.name!r}")
        if args.episodes < 1 or args.seed < 0:
            raise ToolError("--episodes must be >= 1 and --seed >= 0")
        spec: dict[str, list[tuple[Path, bool]]] = {}
        for label, *runs in args.group:
            if not runs:
                raise ToolError(f"--group {label}: give the group's run folders after its label")
            if label in spec:
                raise ToolError(f"--group {label}: the label is used twice")
            parsed = [run_folders.parse_run_spec(r) for r in runs]
            spec[label] = [(path, args.best or best) for path, best in parsed]
        levels = (robustness.load_levels(args.levels) if args.levels
                  else robustness.DEFAULT_LADDER)
        groups = {label: [load_or_fly(r, levels, args.episodes, args.seed, args.levels,
                                      best, cli) for r, best in runs]
                  for label, runs in spec.items()}
        figure = Path(args.figures) / f"robustness_{args.name}.png"
        rel = os.path.relpath(figure, Path(args.results).parent) if args.results else str(figure)
        md = table(groups, args.episodes, rel)
        if args.bar:
            md += "\n" + bar_table(groups, {label: [r.name + ("@best" if b else "")
                                                     for r, b in runs]
                                             for label, runs in spec.items()})
        doc = None
        if args.results:
            doc = Path(args.results)
            begin = f"<!-- robustness:{args.name} begin (jsbsim-mxs results robustness-table) -->"
            end = f"<!-- robustness:{args.name} end -->"
            parts = between_markers(doc.read_text() if doc.is_file() else "", begin, end)
            if parts is None:
                raise ToolError(f"{doc}: add the markers {begin} and {end} where the table goes")
            doc_text = f"{parts[0]}\n\n{md}\n{parts[1]}"
        png = plot_comparison(groups, title=f"Robustness over the ladder: "
                                            f"{' vs '.join(groups)} ({args.episodes} episodes "
                                            "per level and run)")
    except (ToolError, robustness.LadderError, run_folders.RunError) as exc:
        print(f"robustness_table: error: {exc}", file=sys.stderr)
        return 2
    write_atomic(figure, png)
    if doc is not None:
        write_atomic(doc, doc_text)
        print(f"wrote {doc}", file=sys.stderr)
    print(f"wrote {figure}", file=sys.stderr)
    print(md, end="")
    return 0

