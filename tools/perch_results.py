"""Collect the perched-landing runs into docs/RESULTS.md and docs/figures/perch_*.png.

Reads RUNS/perch-s<SEED>/ (metadata.json, eval/summary.json and figures, as `jsbsim-mxs train
--config examples/perch.toml` writes them), and for each seed also flies ``--episodes``
deterministic episodes from noisy starts (airspeed 15 ± ``--airspeed-noise`` m/s, flight path
± ``--gamma-noise`` rad, drawn from seeds 0..N-1) to say how robust the perch is. Writes the
table between the markers below in docs/RESULTS.md and copies the best seed's figures. The
*margin* of a flight is its closest approach to the success test, in the test's own units: the
least over the flight of max(d / radius, V / max_speed, pitch term), so <= 1 is a perch.
``--iterations RUN ...`` prints the same for other run folders (earlier reward designs) without
writing anything. Usage:

    python tools/perch_results.py --runs /work/logs/issue12/runs [--out docs] [--episodes 20]
    python tools/perch_results.py --iterations RUN [RUN ...]
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import tomllib
from pathlib import Path

import numpy as np

BEGIN, END = "<!-- perch: begin (tools/perch_results.py) -->", "<!-- perch: end -->"


def noisy_success(run: Path, episodes: int, airspeed_noise: float, gamma_noise: float
                  ) -> tuple[int, list[str]]:
    """Successes over ``episodes`` noisy starts, and the end reasons seen."""
    from jsbsim_mxs.evaluate import _make_env, fly_episode, load_model

    model = load_model(run)
    env = _make_env(run, model, airspeed_noise=airspeed_noise, gamma_noise=gamma_noise)
    wins, reasons = 0, set()
    for seed in range(episodes):
        _, summary = fly_episode(model, env, seed=seed)
        wins += summary["success"]
        reasons.add(summary["end_reason"])
    return wins, sorted(reasons)


def flight_margin(run: Path) -> dict:
    """The closest approach to the success test of the run's evaluation flight.

    Reads the perch geometry from config.toml as plain TOML (earlier designs had other reward
    keys, so it is not validated) with the example's defaults, and eval/output.csv."""
    from jsbsim_mxs import trajectory

    env = tomllib.loads((run / "config.toml").read_text())["env"]
    xp, zp = env.get("ahead", 20.0), env.get("below", 5.0)
    radius, vmax = env.get("radius", 1.0), env.get("max_speed", 3.0)
    lo, hi = (math.radians(env.get(k, d)) for k, d in (("min_pitch_deg", 45.0),
                                                       ("max_pitch_deg", 135.0)))
    t = trajectory.read_csv(run / "eval" / "output.csv")
    d = np.hypot(t["x"] - xp, t["z"] - zp)
    v = np.sqrt(t["u"] ** 2 + t["v"] ** 2 + t["w"] ** 2)
    excess = np.maximum(np.maximum(lo - t["pitch"], t["pitch"] - hi), 0.0)
    pitch_term = np.where(excess > 0, 1.0 + excess / math.radians(45.0), 0.0)
    margin = np.maximum(np.maximum(d / radius, v / vmax), pitch_term)
    i = int(margin.argmin())
    return {"margin": float(margin[i]), "t": float(t["time"][i]), "d": float(d[i]),
            "v": float(v[i]), "pitch": math.degrees(t["pitch"][i])}


def _margin_text(m: dict) -> str:
    return (f"{m['margin']:.2f} at {m['t']:.2f} s: {m['d']:.2f} m, {m['v']:.2f} m/s, "
            f"pitch {m['pitch']:.0f}°")


def iterations(runs: list[Path]) -> str:
    lines = ["| run | steps | end | episode reward | best margin (≤ 1 perches) |",
             "| --- | --- | --- | --- | --- |"]
    for run in runs:
        meta = json.loads((run / "metadata.json").read_text())
        first = json.loads((run / "eval" / "summary.json").read_text())["manoeuvres"]["perch"][
            "first_episode"]
        lines.append(f"| {run.name} | {meta['timesteps_done']:,} | {first['end_reason']} "
                     f"({first['steps'] / 100:.2f} s) | {first['episode_reward']:.1f} | "
                     f"{_margin_text(flight_margin(run))} |")
    return "\n".join(lines)


def row(run: Path, args: argparse.Namespace) -> dict:
    meta = json.loads((run / "metadata.json").read_text())
    first = json.loads((run / "eval" / "summary.json").read_text())["manoeuvres"]["perch"][
        "first_episode"]
    f = first["final_state"]
    wins, reasons = noisy_success(run, args.episodes, args.airspeed_noise, args.gamma_noise)
    return {
        "run": run, "seed": meta["seed"], "steps": meta["timesteps_done"],
        "wall_min": meta["wall_time_s"] / 60, "steps_per_s": meta["steps_per_s"],
        "terminal": first["terminal_reward"], "episode": first["episode_reward"],
        "success": first["success"], "end": first["end_reason"], "n": first["steps"],
        "distance": first["terms"].get("distance", math.nan),
        "speed": math.sqrt(f["u"] ** 2 + f["w"] ** 2), "pitch": f["pitch_deg"],
        "wins": wins, "reasons": reasons, "margin": flight_margin(run),
    }


def table(rows: list[dict], args: argparse.Namespace) -> str:
    lines = [
        f"| seed | steps | wall time | steps/s | terminal reward | episode reward | success | end "
        f"| end state | best margin (≤ 1 perches) | noisy starts: successes of {args.episodes} |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['seed']} | {r['steps']:,} | {r['wall_min']:.1f} min | {r['steps_per_s']:.0f} "
            f"| {r['terminal']:.3f} | {r['episode']:.3f} | {'yes' if r['success'] else 'no'} "
            f"| {r['end']} ({r['n'] / 100:.2f} s) | {r['distance']:.2f} m from the perch, "
            f"{r['speed']:.2f} m/s, pitch {r['pitch']:.1f}° | {_margin_text(r['margin'])} "
            f"| {r['wins']} "
            f"({', '.join(r['reasons'])}) |")
    return "\n".join(lines)


def robustness_table(rows: list[dict]) -> str:
    """Success per level of `jsbsim-mxs robustness` (RUN/robustness/robustness.json), if every
    seed has one; else ""."""
    found = [r["run"] / "robustness" / "robustness.json" for r in rows]
    if not all(p.is_file() for p in found):
        return ""
    results = [json.loads(p.read_text()) for p in found]
    lines = ["| level | " + " | ".join(f"seed {r['seed']}" for r in rows) + " |",
             "| --- |" + " --- |" * len(rows)]
    for i, level in enumerate(results[0]["levels"]):
        cells = []
        for res in results:
            m = res["levels"][i]["manoeuvres"]["perch"]
            cells.append(f"{m['successes']}/{m['episodes']}")
        lines.append(f"| {level['name']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=Path)
    ap.add_argument("--iterations", type=Path, nargs="+", metavar="RUN")
    ap.add_argument("--out", type=Path, default=Path("docs"))
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--airspeed-noise", type=float, default=1.0)
    ap.add_argument("--gamma-noise", type=float, default=0.1)
    args = ap.parse_args()
    if args.iterations:
        print(iterations(args.iterations))
        return
    if args.runs is None:
        ap.error("give --runs DIR or --iterations RUN ...")
    runs = sorted(p for p in args.runs.glob("perch-s*") if (p / "eval" / "summary.json").is_file())
    if not runs:
        raise SystemExit(f"no finished perch-s* runs under {args.runs}")
    rows = sorted((row(run, args) for run in runs), key=lambda r: r["seed"])
    best = max(rows, key=lambda r: (r["success"], r["wins"], r["episode"]))
    text = table(rows, args)
    rob = robustness_table(rows)
    if rob:
        text += ("\n\nThe robustness ladder (`jsbsim-mxs robustness RUN`, default ladder, 50 "
                 "seeded episodes per level), perches per level:\n\n" + rob)
    text += (f"\n\nBest seed: {best['seed']} (figures below). Noisy starts: airspeed 15 ± "
             f"{args.airspeed_noise:g} m/s and flight path ± {args.gamma_noise:g} rad, "
             f"uniform, seeds 0..{args.episodes - 1}, deterministic policy.\n"
             "![Perch side](figures/perch_side.png)\n![Perch traces](figures/perch_traces.png)")
    figures = args.out / "figures"
    for name in ("side", "traces"):
        shutil.copyfile(best["run"] / "eval" / f"{name}.png", figures / f"perch_{name}.png")
    results = args.out / "RESULTS.md"
    page = results.read_text()
    if BEGIN in page:
        head, rest = page.split(BEGIN, 1)
        page = head + BEGIN + "\n" + text + "\n" + END + rest.split(END, 1)[1]
    else:
        page = page.rstrip("\n") + f"\n\n{BEGIN}\n{text}\n{END}\n"
    tmp = results.with_suffix(".md.tmp")
    tmp.write_text(page)
    tmp.replace(results)
    print(text)


if __name__ == "__main__":
    main()
