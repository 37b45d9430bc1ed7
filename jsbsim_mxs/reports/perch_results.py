"""Collect the perched-landing runs into docs/RESULTS.md and docs/figures/perch_*.png.

Reads RUNS/perch-s<SEED>/ (metadata.json, eval/summary.json, eval/output.csv and figures, as
`jsbsim-mxs train --config examples/perch.toml` writes them) and measures, per seed:

- the deterministic evaluation from the published start (the project's test of a run): terminal
  and episode reward, success, end, and the flight's *margin*, its closest approach to the
  success test in the test's own units: the least over the flight of
  max(d / radius, V / max_speed, pitch term), so <= 1 is a perch;
- how often it perches: the stochastic policy (actions sampled, as in training) over
  ``--episodes`` episodes from the published start (env and torch seeds 0..N-1); the
  deterministic policy from noisy starts (airspeed 15 ± ``--airspeed-noise`` m/s, flight
  path ± ``--gamma-noise`` rad, seeds 0..N-1); and which checkpoints' deterministic flights
  perch;
- with RUN/robustness/robustness.json (`jsbsim-mxs robustness RUN`), perches per level.

Writes the tables between the markers below in docs/RESULTS.md and copies the best seed's
figures. ``--iterations RUN ...`` prints the first table for other run folders (earlier reward
designs, whose configs hold other keys) and writes nothing. Usage:

    jsbsim-mxs results perch --runs /work/logs/issue12/runs [--out docs] [--episodes 50]
    jsbsim-mxs results perch --iterations RUN [RUN ...]
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import tomllib
from pathlib import Path

import numpy as np

from ..envs.env import MXSEnv
from ..envs.episodes import fly_episode
from ..flight import trajectory
from ..training import runs

BEGIN, END = "<!-- perch: begin (jsbsim-mxs results perch) -->", "<!-- perch: end -->"


def flight_margin(run: Path) -> dict:
    """The closest approach to the success test of the run's evaluation flight.

    Reads the perch geometry from config.toml as plain TOML (earlier designs had other reward
    keys, so it is not validated) with the example's defaults, and eval/output.csv."""
    env = tomllib.loads((run / "config.toml").read_text())["env"]
    xp, zp = env.get("ahead", 20.0), env.get("below", 5.0)
    radius, vmax = env.get("radius", 1.0), env.get("max_speed", 3.0)
    lo, hi = (math.radians(env.get(k, d)) for k, d in (("min_pitch_deg", 45.0),
                                                       ("max_pitch_deg", 135.0)))
    t = trajectory.read_csv(run / "eval" / "output.csv")
    q_least = math.degrees(float(t["q"].min()))
    d = np.hypot(t["x"] - xp, t["z"] - zp)
    v = np.sqrt(t["u"] ** 2 + t["v"] ** 2 + t["w"] ** 2)
    excess = np.maximum(np.maximum(lo - t["pitch"], t["pitch"] - hi), 0.0)
    pitch_term = np.where(excess > 0, 1.0 + excess / math.radians(45.0), 0.0)
    margin = np.maximum(np.maximum(d / radius, v / vmax), pitch_term)
    i = int(margin.argmin())
    return {"margin": float(margin[i]), "t": float(t["time"][i]), "d": float(d[i]),
            "v": float(v[i]), "pitch": math.degrees(t["pitch"][i]), "q_least": q_least}


def _margin_text(m: dict) -> str:
    return (f"{m['margin']:.2f} at {m['t']:.2f} s: {m['d']:.2f} m, {m['v']:.2f} m/s, "
            f"pitch {m['pitch']:.0f}°")


def evaluation(run: Path) -> dict:
    """The deterministic evaluation that training wrote (eval/), with its margin."""
    meta = json.loads((run / "metadata.json").read_text())
    first = json.loads((run / "eval" / "summary.json").read_text())["manoeuvres"]["perch"][
        "first_episode"]
    return {"run": run, "seed": meta["seed"], "steps": meta["timesteps_done"],
            "wall_min": meta["wall_time_s"] / 60, "steps_per_s": meta["steps_per_s"],
            "terminal": first["terminal_reward"], "episode": first["episode_reward"],
            "success": first["success"], "end": first["end_reason"], "n": first["steps"],
            "margin": flight_margin(run)}


def training_curve(run: Path) -> tuple[float, int, float]:
    """Largest and last mean episode reward of training (TensorBoard rollout/ep_rew_mean, over
    SB3's last 100 episodes), with the step of the largest."""
    # heavy: TensorBoard's reader
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    files = sorted((run / "tb").rglob("events.out.tfevents.*"))
    acc = EventAccumulator(str(files[-1]))
    acc.Reload()
    points = [(e.value, e.step) for e in acc.Scalars("rollout/ep_rew_mean")]
    best = max(points)
    return best[0], best[1], points[-1][0]


def perch_counts(run: Path, args: argparse.Namespace) -> dict:
    """Perches of the stochastic policy, of the deterministic one from noisy starts, and of each
    checkpoint's deterministic flight from the published start."""
    import torch  # heavy


    model = runs.load_model(run)
    cfg = runs.load_config(run)
    env = MXSEnv(**cfg.env_kwargs())
    stochastic = 0
    for k in range(args.episodes):
        torch.manual_seed(k)  # the sampled actions come from torch's generator
        stochastic += fly_episode(model, env, seed=k, deterministic=False)[1]["success"]
    noisy_env = MXSEnv(**cfg.with_overrides({"env.airspeed_noise": args.airspeed_noise,
                                             "env.gamma_noise": args.gamma_noise}).env_kwargs())
    noisy = sum(fly_episode(model, noisy_env, seed=k)[1]["success"] for k in range(args.episodes))
    checkpoints = []
    for path in (run / "checkpoints").glob("ckpt_*_steps.zip"):
        steps = int(re.search(r"ckpt_(\d+)_steps", path.name).group(1))
        _, summary = fly_episode(runs.load_model(run, f"checkpoints/{path.name}"), env, seed=0)
        checkpoints.append((steps, summary["success"]))
    std = model.policy.log_std.exp().tolist()  # the final action noise: elevator rate, throttle
    return {"stochastic": stochastic, "noisy": noisy, "checkpoints": sorted(checkpoints),
            "std": std, "curve": training_curve(run)}


def iterations(runs: list[Path]) -> str:
    lines = ["| run | steps | end | episode reward | best margin (≤ 1 perches) |",
             "| --- | --- | --- | --- | --- |"]
    for run in runs:
        r = evaluation(run)
        lines.append(f"| {run.name} | {r['steps']:,} | {r['end']} ({r['n'] / 100:.2f} s) | "
                     f"{r['episode']:.1f} | {_margin_text(r['margin'])} |")
    return "\n".join(lines)


def tables(rows: list[dict], counts: list[dict], args: argparse.Namespace) -> str:
    out = ["| seed | steps | wall time | steps/s | terminal reward | episode reward | success "
           "| end | best margin (≤ 1 perches) | least pitch rate |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        out.append(f"| {r['seed']} | {r['steps']:,} | {r['wall_min']:.1f} min | "
                   f"{r['steps_per_s']:.0f} | {r['terminal']:.3f} | {r['episode']:.3f} | "
                   f"{'yes' if r['success'] else 'no'} | {r['end']} ({r['n'] / 100:.2f} s) | "
                   f"{_margin_text(r['margin'])} | {r['margin']['q_least']:.0f}°/s |")
    n = args.episodes
    out += ["", f"| seed | stochastic policy: perches of {n} | deterministic, noisy starts: "
            f"perches of {n} | checkpoints whose deterministic flight perches | final action "
            "std (elevator rate rad/s, throttle) | training mean episode reward: largest (at) "
            "and last |",
            "| --- | --- | --- | --- | --- | --- |"]
    for r, c in zip(rows, counts, strict=True):
        good = [f"{s // 1000}k" for s, ok in c["checkpoints"] if ok]
        top, at, last = c["curve"]
        out.append(f"| {r['seed']} | {c['stochastic']} | {c['noisy']} | "
                   f"{', '.join(good) or 'none'} of {len(c['checkpoints'])} | "
                   f"{c['std'][0]:.2f}, {c['std'][1]:.2f} | {top:.0f} ({at // 1000}k), "
                   f"{last:.0f} |")
    return "\n".join(out)


def robustness_table(rows: list[dict]) -> str:
    """Perches per level of `jsbsim-mxs robustness` (RUN/robustness/robustness.json), if every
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


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=Path)
    ap.add_argument("--iterations", type=Path, nargs="+", metavar="RUN")
    ap.add_argument("--out", type=Path, default=Path("docs"))
    ap.add_argument("--episodes", type=int, default=50)
    ap.add_argument("--airspeed-noise", type=float, default=1.0)
    ap.add_argument("--gamma-noise", type=float, default=0.1)
    args = ap.parse_args(argv)
    if args.iterations:
        print(iterations(args.iterations))
        return 0
    if args.runs is None:
        ap.error("give --runs DIR or --iterations RUN ...")
    runs = sorted(p for p in args.runs.glob("perch-s*") if (p / "eval" / "summary.json").is_file())
    if not runs:
        raise SystemExit(f"no finished perch-s* runs under {args.runs}")
    rows = sorted((evaluation(run) for run in runs), key=lambda r: r["seed"])
    counts = [perch_counts(r["run"], args) for r in rows]
    best = max(zip(rows, counts, strict=True),
               key=lambda rc: (rc[0]["success"], rc[1]["stochastic"], rc[0]["episode"]))[0]
    text = tables(rows, counts, args)
    rob = robustness_table(rows)
    if rob:
        text += ("\n\nThe robustness ladder (`jsbsim-mxs robustness RUN`, default ladder, 50 "
                 "seeded episodes per level, deterministic policy), perches per level:\n\n" + rob)
    text += (f"\n\nNoisy starts: airspeed 15 ± {args.airspeed_noise:g} m/s and flight path "
             f"± {args.gamma_noise:g} rad, uniform. Best seed: {best['seed']}; its deterministic "
             "evaluation flight:\n\n"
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

    return 0
