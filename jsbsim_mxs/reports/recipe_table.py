"""A recipe against the published settings, for docs/RESULTS.md: success rate and terminal reward
over seeds, and the learning curves.

Every run, published or recipe, is flown here once per manoeuvre, deterministically, from the
published preset's start (the start, airspeed, start noise and wind of --preset, or of the first
--published run's config: still air and no noise except for run G's own start noise), with seed
0; that is the "Success" test of docs/MANOEUVRES.md, so a recipe trained in randomised wind is
judged in the published conditions. Nothing is written into the run folders. Wall time and steps
come from each run's metadata.json; the curves from the recipe runs' evaluations.csv (the evaluation
during training, in the run's own conditions).

Prints a markdown table (per manoeuvre and settings: seeds, steps, successes, terminal reward
median, quartiles and best, wall time median, then each seed's terminal reward, marked ✓ or
followed by why it failed: what failed in the success test, or the broken limit; the recipe twice
when every recipe run has a best_model.zip: its final model.zip, and the model that did best in
the evaluation during training, which for a run without start noise is this very flight) and draws
docs/figures/recipe_NAME.png. With --results the table replaces the part of that file between
`<!-- recipe:NAME begin (jsbsim-mxs results recipe-table) -->` and
`<!-- recipe:NAME end -->`. Usage:

    jsbsim-mxs results recipe-table --name E --published runs/paper/E-s{0,1,2} \\
        --recipe sweeps/E-wind/trials/E-wind-*-s* [--figures docs/figures] \\
        [--results docs/RESULTS.md]
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path
from typing import Any

from ..envs.episodes import evaluate_policy
from ..envs.options import BY_NAME, LADDER_KEYS
from ..files import between_markers, write_atomic
from ..training import runs
from ..training.config import ConfigError, load_preset
from ..tune.sweep import read_curve

# The env keys that make "the published start": copied from the published config onto each run's
# (the start, and every disturbance: wind, start noise, airframe, latency, sensor errors).
CONDITIONS = ("start", "airspeed", *LADDER_KEYS)


def fail(msg: str) -> None:
    print(f"recipe_table: {msg}", file=sys.stderr)
    raise SystemExit(2)


def conditions(env: dict[str, Any]) -> dict[str, Any]:
    return {f"env.{k}": env.get(k, BY_NAME[k].default) for k in CONDITIONS}


def fly(run: Path, conds: dict[str, Any], model: str = runs.MODEL) -> dict[str, Any]:
    """One run's `model`: the run's seed, steps, wall time and, per manoeuvre, success and
    terminal reward."""
    meta = runs.read_metadata(run)
    cfg = runs.load_config(run).with_overrides(conds, source="the published conditions")
    result = evaluate_policy(runs.load_model(run, model), cfg.make_env(), episodes=1, seed=0)
    flights = {m: {"success": r["success_rate"] == 1.0, "terminal": r["terminal_reward_mean"],
                   "end": next(iter(r["end_reasons"])), "missed": next(iter(r["missed"]), None)}
               for m, r in result.items() if m != "all"}
    return {"run": run, "seed": int(meta["seed"]), "steps": int(meta["timesteps_done"]),
            "wall_min": float(meta["wall_time_s"]) / 60.0, "flights": flights}


def _q(xs: list[float]) -> str:
    if len(xs) < 2:
        return "–"
    q1, _, q3 = statistics.quantiles(xs, n=4, method="inclusive")
    return f"{q1:.2f} – {q3:.2f}"


def _why(entry: dict[str, Any], manoeuvre: str) -> str:
    """' ✓' for a success, else why not: what failed in the success test, or how it ended."""
    f = entry["flights"][manoeuvre]
    why = " ✓" if f["success"] else f" ({f.get('missed') or f['end']})"
    return why.replace("|", "\\|")  # a user's manoeuvre may write one; it would split the cell


def render(groups: dict[str, list[dict[str, Any]]]) -> str:
    lines = ["| manoeuvre | settings | seeds | steps | success | terminal reward: median | "
             "quartiles | best | wall time (median) | per seed (✓ success) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    manoeuvres = list(next(iter(groups.values()))[0]["flights"])
    for m in manoeuvres:
        for label, entries in groups.items():
            entries = sorted(entries, key=lambda e: e["seed"])
            rewards = [e["flights"][m]["terminal"] for e in entries]
            wins = sum(e["flights"][m]["success"] for e in entries)
            seeds = ", ".join(f"{e['seed']}: {e['flights'][m]['terminal']:.2f}{_why(e, m)}"
                              for e in entries)
            steps = sorted({e["steps"] for e in entries})
            wall = statistics.median(e["wall_min"] for e in entries)
            lines.append(
                f"| {m} | {label} | {len(entries)} | {'/'.join(f'{s:,}' for s in steps)} "
                f"| {wins} of {len(entries)} | {statistics.median(rewards):.3f} | {_q(rewards)} "
                f"| {max(rewards):.3f} | {wall:.1f} min "
                f"| {seeds} |")
    return "\n".join(lines) + "\n"


def plot(name: str, recipe: list[dict[str, Any]], published_median: float | None,
         path: Path, label: str = "recipe") -> bool:
    """The recipe's evaluation curves: each seed, and their median where all seeds have one."""
    import matplotlib  # heavy

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # heavy

    curves = {e["seed"]: read_curve(e["run"]) for e in recipe}
    curves = {s: c for s, c in curves.items() if c}
    if not curves:
        return False
    fig, (ax_r, ax_s) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for seed, c in sorted(curves.items()):
        x = [p["timesteps"] for p in c]
        ax_r.plot(x, [p["terminal_reward"] for p in c], lw=0.8, alpha=0.6, label=f"seed {seed}")
        ax_s.plot(x, [p["success"] for p in c], lw=0.8, alpha=0.6)
    common = sorted(set.intersection(*({p["timesteps"] for p in c} for c in curves.values())))
    if len(curves) > 1 and common:
        at = {s: {p["timesteps"]: p for p in c} for s, c in curves.items()}
        for ax, key in ((ax_r, "terminal_reward"), (ax_s, "success")):
            ax.plot(common, [statistics.median(at[s][t][key] for s in at) for t in common],
                    color="k", lw=2, label="median" if key == "terminal_reward" else None)
    if published_median is not None:
        ax_r.axhline(published_median, color="tab:red", ls="--", lw=1,
                     label="published median (final)")
    if min(p["terminal_reward"] for c in curves.values() for p in c) < -100:
        ax_r.set_yscale("symlog", linthresh=10)  # the -1000 of a broken limit beside 0..150
    ax_r.set_ylabel("terminal reward")
    ax_s.set_ylabel("success rate")
    ax_s.set_xlabel("training steps")
    ax_r.set_title(f"{label.capitalize()} {name}: evaluation during training, in the run's own "
                   "conditions", fontsize=10)
    ax_r.legend(fontsize=7, ncol=2)
    for ax in (ax_r, ax_s):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)
    return True


def _markers(path: Path, name: str) -> tuple[str, str]:
    """The text of `path` before and after NAME's table (markers kept), or a one-line error."""
    begin = f"<!-- recipe:{name} begin (jsbsim-mxs results recipe-table) -->"
    end = f"<!-- recipe:{name} end -->"
    try:
        doc = path.read_text(encoding="utf-8")
    except OSError as exc:
        fail(f"{path}: unreadable ({exc.strerror})")
    parts = between_markers(doc, begin, end)
    if parts is None:
        fail(f"{path}: needs one {begin!r} and, after it, one {end!r}")
    return parts[0] + "\n", parts[1]


def splice(path: Path, name: str, text: str) -> None:
    head, tail = _markers(path, name)
    write_atomic(path, (head + text + tail).encode())


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    p = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    p.add_argument("--name", required=True, help="the recipe's name (table marker, figure)")
    p.add_argument("--published", nargs="*", type=Path, default=[],
                   help="run folders trained with the published preset")
    p.add_argument("--preset", help="the published preset whose start the runs fly from "
                                    "(default: the first --published run's config)")
    p.add_argument("--recipe", nargs="+", type=Path, required=True,
                   help="run folders trained with the recipe")
    p.add_argument("--label", default="recipe",
                   help='what the --recipe runs are called in the rows and the figure, e.g. '
                        '"tried" for a candidate that is not a recipe (default: recipe)')
    p.add_argument("--figures", type=Path, default=Path("docs/figures"))
    p.add_argument("--results", type=Path, help="splice the table into this markdown file")
    a = p.parse_args(argv)
    for run in [*a.published, *a.recipe]:
        if not runs.is_run(run) or not (run / runs.MODEL).is_file():
            fail(f"{run}: not a finished run folder (no {runs.MODEL})")
    if not a.published and not a.preset:
        fail("give --published runs, or --preset for the conditions to fly in")
    if a.results is not None:
        _markers(a.results, a.name)  # checked before anything is flown or drawn
    try:
        conds = conditions(load_preset(a.preset).env if a.preset
                           else runs.load_config(a.published[0]).env)
        groups = {"published": [fly(r, conds) for r in a.published]} if a.published else {}
        groups[a.label] = [fly(r, conds) for r in a.recipe]
        if all((r / runs.BEST_MODEL).is_file() for r in a.recipe):
            groups[f"{a.label}, best evaluated"] = [fly(r, conds, runs.BEST_MODEL)
                                                    for r in a.recipe]
    except (runs.RunError, ConfigError) as exc:
        fail(str(exc))
    table = render(groups)
    pub = [f["terminal"] for e in groups.get("published", []) for f in e["flights"].values()]
    one = len(groups[a.label][0]["flights"]) == 1
    figure = a.figures / f"recipe_{a.name}.png"
    if plot(a.name, groups[a.label], statistics.median(pub) if pub and one else None, figure,
            a.label):
        table += f"\n![{a.label.capitalize()} {a.name}: learning curves](figures/{figure.name})\n"
    print(table)
    if a.results is not None:
        splice(a.results, a.name, table)
    return 0

