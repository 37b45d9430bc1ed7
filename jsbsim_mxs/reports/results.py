"""Collect the paper-reproduction runs into docs/RESULTS.md and docs/figures/.

Reads runs/paper/<RUN>-s<SEED>/ (metadata.json, eval/summary.json, eval figures) as written
by `jsbsim-mxs results reproduce`, flies the linked descent-then-hover of run G's best seed, and
writes the tables: per run and seed the wall time, steps/s, terminal reward, end reason and end
state, and the median over seeds. The comparison with the paper is in docs/RESULTS.md's
hand-written part, kept between the markers below. Usage:

    jsbsim-mxs results paper [--runs runs/paper] [--out docs] [--only G]
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
from collections.abc import Callable
from pathlib import Path

BEGIN, END = "<!-- tables: begin (jsbsim-mxs results paper) -->", "<!-- tables: end -->"
PAPER = {
    "A": "descent within 30 m: dives, pitches nose up near the end to bleed energy",
    "B": "descent through (10, -2) and (30, 5) within 45 m: pitches up for the first waypoint, "
         "then dives for the second; waypoint reward 52% of the total",
    "C": "transition to hover: ≈10 m height gain, episode timed out (u still a little high), "
         "rapid high-alpha transition when the throttle comes back at ≈1.8 s",
    "D": "turn-around: completes with a significant height change",
    "E": "climb within 30 m holding airspeed; pitch reducing at the end but not level; "
         "≈20 min of training on a laptop",
    "F": "one network: hover or descent by the one-hot, from identical starts",
    "G": "as F with start noise: pitch closer to 0 at the end of the descent and closer to "
         "vertical in the hover; linked descent then hover ends near vertical, still moving",
}


def _key_numbers(s: dict) -> str:
    f = s["final_state"]
    m = s["manoeuvre"]
    if m == "hover":
        extra = f"height gained {s['height_gained_m']:.2f} m, u {f['u']:.2f}, w {f['w']:.2f}"
    elif m == "descent":
        extra = f"drop {s['drop_m']:.2f} m, speed {f['airspeed']:.2f} m/s"
    elif m == "turnaround":
        extra = f"{s['steps_taken']} steps, z {f['z']:.2f} m"
    else:
        extra = f"height {-f['z']:.2f} m, u {f['u']:.2f} m/s"
    return f"{extra}, pitch {f['pitch_deg']:.1f}°"


def collect(runs: Path) -> dict[str, list[dict]]:
    table: dict[str, list[dict]] = {}
    for folder in sorted(runs.glob("?-s*")):
        summary, meta = folder / "eval" / "summary.json", folder / "metadata.json"
        if not (summary.is_file() and meta.is_file() and (folder / "model.zip").is_file()):
            continue
        table.setdefault(folder.name[0], []).append({
            "folder": folder, "meta": json.loads(meta.read_text()),
            "summary": json.loads(summary.read_text())})
    return table


def score(entry: dict) -> float:
    return sum(m["terminal_reward_mean"] for m in entry["summary"]["manoeuvres"].values())


def render(table: dict[str, list[dict]], figures: Path, runs: str = "ABCDEFG",
           cli: Callable[[list[str]], int] | None = None) -> str:
    """The tables block; `cli` (jsbsim-mxs's main) flies run G's linked flight."""
    lines = []
    for run in runs:
        entries = table.get(run, [])
        lines += [f"### Run {run}", "", f"Paper: {PAPER[run]}.", ""]
        if not entries:
            lines += ["Not trained yet.", ""]
            continue
        lines += ["| seed | wall time | steps/s | manoeuvre | terminal reward | episode reward "
                  "| end | end state |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
        for e in sorted(entries, key=lambda e: e["meta"]["seed"]):
            m = e["meta"]
            for name, r in e["summary"]["manoeuvres"].items():
                s = r["first_episode"]
                lines.append(f"| {m['seed']} | {m['wall_time_s'] / 60:.1f} min | "
                             f"{m['steps_per_s']:.0f} | {name} | {s['terminal_reward']:.3f} | "
                             f"{s['episode_reward']:.3f} | {s['end_reason']} | "
                             f"{_key_numbers(s)} |")
        for name in entries[0]["summary"]["manoeuvres"]:
            rewards = [e["summary"]["manoeuvres"][name]["first_episode"]["terminal_reward"]
                       for e in entries]
            wall = statistics.median(e["meta"]["wall_time_s"] for e in entries) / 60
            rate = statistics.median(e["meta"]["steps_per_s"] for e in entries)
            episode = [e["summary"]["manoeuvres"][name]["first_episode"]["episode_reward"]
                       for e in entries]
            lines.append(f"| median of {len(entries)} | {wall:.1f} min | {rate:.0f} | {name} | "
                         f"{statistics.median(rewards):.3f} | {statistics.median(episode):.3f} "
                         "| | |")
        best = max(entries, key=score)
        lines += ["", f"Best seed: {best['meta']['seed']} (figures below)."]
        for png in sorted((best["folder"] / "eval").glob("*.png")):
            if png.name.startswith("output_"):
                continue
            target = figures / f"{run}_{png.name}"
            shutil.copyfile(png, target)
            lines.append(f"![Run {run} {png.stem}](figures/{target.name})")
        lines.append("")
    if "G" in runs and table.get("G") and cli is not None:
        best = max(table["G"], key=score)
        cli(["link", str(best["folder"]), "--sequence", "descent,hover"])
        link = json.loads((best["folder"] / "eval" / "link_descent_hover.json").read_text())
        lines += ["### Run G linked: descent, then hover from the state reached", ""]
        for seg in link["segments"]:
            lines.append(f"- {seg['manoeuvre']}: {seg['steps']} steps, ended by "
                         f"{seg['end_reason']}, terminal reward {seg['terminal_reward']:.3f}; "
                         f"{_key_numbers(seg)}")
        for name in link["figures"]:
            shutil.copyfile(best["folder"] / "eval" / name, figures / f"G_{name}")
            lines.append(f"![Run G linked](figures/G_{name})")
        lines.append("")
    return "\n".join(lines)


def _sections(body: str) -> dict[str, str]:
    """The tables block cut at its '### Run X' headings, heading -> text."""
    parts: dict[str, str] = {}
    for chunk in body.split("\n### ")[1:] if body.startswith("\n") else body.split("### ")[1:]:
        heading = chunk.split("\n", 1)[0]
        parts[heading.split(":")[0]] = "### " + chunk.rstrip("\n") + "\n"
    return parts


def main(argv: list[str] | None = None, prog: str | None = None,
         cli: Callable[[list[str]], int] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    ap.add_argument("--runs", default="runs/paper")
    ap.add_argument("--out", default="docs")
    ap.add_argument("--only", default="ABCDEFG",
                    help="rewrite only these runs' sections (e.g. G), keeping the others")
    args = ap.parse_args(argv)
    out = Path(args.out)
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    only = args.only.upper()
    body = render(collect(Path(args.runs)), figures, only, cli)
    doc = out / "RESULTS.md"
    text = doc.read_text() if doc.is_file() else f"# Results\n\n{BEGIN}\n{END}\n"
    head, _, rest = text.partition(BEGIN)
    old, _, tail = rest.partition(END)
    if only != "ABCDEFG":
        merged = {**_sections(old), **_sections("\n" + body)}
        order = [f"Run {r}" for r in "ABCDEFG"] + ["Run G linked"]
        body = "\n".join(merged[k] for k in order if k in merged)
    doc.write_text(f"{head}{BEGIN}\n\n{body}\n{END}{tail}")
    print(f"wrote {doc}")

    return 0
