"""Evaluate a trained run: fly it, write the trajectory, a summary and figures; link manoeuvres.

Files in RUN/eval/: `output.csv`, `side.png`, `traces.png` for the first (or only) manoeuvre,
`<manoeuvre>_output.csv`, `<manoeuvre>_side.png`, `<manoeuvre>_traces.png` for the others,
`summary.json`; `link_<a>_<b>.csv`, `.json`, `_side.png`, `_traces.png` from `link_run`.
`redraw` draws the same figures again from the CSVs (`jsbsim-mxs plot`). Every input is checked
and every episode flown before the first file is written, and each file is written atomically.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.episodes import STATE_COLS, aggregate, fly_episode
from ..files import check_output, write_atomic
from ..flight import trajectory
from ..plots.plots import plot_side_view, plot_traces
from ..plots.plots3d import plot_flight_3d
from ..policy import load_policy
from ..training import runs
from ..training.config import ConfigError, RunConfig
from ..training.runs import RunError

__all__ = ["STATE_COLS", "evaluate_run", "figure_plan", "fly_episode", "link_run", "load_model",
           "redraw"]

MAX_EPISODES = 100_000


def load_model(run: Path, name: str = runs.MODEL):
    """A run's model (kept here for callers written before `jsbsim_mxs.training.runs`)."""
    return runs.load_model(Path(run), name)


def _config(run: Path, overrides: dict[str, Any] | None = None) -> RunConfig:
    cfg = runs.load_config(run)
    if overrides:
        try:
            cfg = cfg.with_overrides(overrides, source="the evaluation options")
        except ConfigError as exc:
            raise RunError(str(exc)) from None
    return cfg


def _env_of(run: Path, cfg: RunConfig):
    try:
        return cfg.make_env()
    except (ValueError, TypeError) as exc:
        # cfg.source names the evaluation options too when they were given: they may be to blame
        raise RunError(f"{cfg.source}: the environment refuses it: {exc}") from None


def _make_env(run: Path, model: Any, cfg: RunConfig | None = None, **env_overrides: Any):
    """The run's env, checked against its model; `env_overrides` (env keys, None = keep the
    run's own) are validated as the config is."""
    if cfg is None:
        cfg = _config(run, {f"env.{k}": v for k, v in env_overrides.items() if v is not None})
    env = _env_of(run, cfg)
    _check_shapes(run, model, env)
    return env


def _check_shapes(run: Path, model: Any, env: Any) -> None:
    if model.observation_space.shape != env.observation_space.shape:
        where = model.folder / "policy.json" if hasattr(model, "spec") else run / runs.MODEL
        raise RunError(f"{where}: observation has {model.observation_space.shape} "
                       f"elements but {run / runs.CONFIG} makes {env.observation_space.shape}: "
                       "model and config do not belong together")


def _eval_folder(run: Path, name: str = runs.EVAL) -> Path:
    out = run / name
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise RunError(f"{out}: exists and is not a folder; move it away to evaluate")
    return out


def _stem(csv_name: str) -> str:
    """The figure prefix for a CSV: output.csv -> "", hover_output.csv -> "hover_",
    link_a_b.csv -> "link_a_b_"."""
    if csv_name == "output.csv":
        return ""
    if csv_name.endswith("_output.csv"):
        return csv_name[: -len("output.csv")]
    return csv_name[: -len(".csv")] + "_"


def figure_plan(run: Path, cfg: RunConfig, csv_names: list[str],
                names: list[str]) -> list[dict[str, Any]]:
    """For each eval CSV: the figures drawn from it, their title and manoeuvre (`names`: the
    env's manoeuvre names, the first one's CSV being output.csv)."""
    plan = []
    for csv_name in csv_names:
        stem = _stem(csv_name)
        if csv_name.startswith("link_"):
            manoeuvre = None  # one per segment, from the CSV's manoeuvre column
            title = f"Linked: {' then '.join(csv_name[len('link_'):-len('.csv')].split('_'))}"
        else:
            manoeuvre = stem[:-1] if stem else names[0]
            title = f"{cfg.description} — {manoeuvre}"
        plan.append({"csv": csv_name, "title": title, "manoeuvre": manoeuvre,
                     "side": f"{stem}side.png", "traces": f"{stem}traces.png"})
    return plan


def _check_figures(folder: Path, plan: list[dict[str, Any]]) -> None:
    for item in plan:
        for key in ("side", "traces"):
            check_output(folder / item[key])


def _marks(env: Any, traj: dict[str, Any], item: dict[str, Any]) -> tuple[str, dict]:
    """The figure's title and the manoeuvre's marks (waypoints, obstacles); for a linked
    flight each segment's, moved with the segment's re-based position."""
    if "segment" not in traj:
        return item["title"], env.rewards[item["manoeuvre"]].marks()
    seg = np.asarray(traj["segment"])
    starts = [0, *(np.flatnonzero(seg[1:] != seg[:-1]) + 1).tolist()]
    names = [str(traj["manoeuvre"][a]) for a in starts]
    marks: dict[str, list] = {"waypoints": [], "obstacles": []}
    for a, name in zip(starts, names, strict=True):
        dx, dz = (0.0, 0.0) if a == 0 else (float(traj["x"][a - 1]), float(traj["z"][a - 1]))
        own = env.rewards[name].marks()
        marks["waypoints"] += [(x + dx, z + dz) for x, z in own.get("waypoints", ())]
        marks["obstacles"] += [(x0 + dx, z0 + dz, x1 + dx, z1 + dz)
                               for x0, z0, x1, z1 in own.get("obstacles", ())]
    return f"Linked: {' then '.join(names)}", marks


def _draw(cols: dict[str, Any], folder: Path, item: dict[str, Any], env: Any) -> list[str]:
    traj = {k: np.asarray(v) for k, v in cols.items()}
    title, marks = _marks(env, traj, item)
    plot_side_view(traj, folder / item["side"], title=title,
                   waypoints=list(marks.get("waypoints") or []) or None,
                   obstacles=list(marks.get("obstacles") or []) or None)
    plot_traces(traj, folder / item["traces"], title=title)
    drawn = [item["side"], item["traces"]]
    if "phi" in traj:  # a 6-DoF flight: the attitude in 3-D too
        name = item["side"].removesuffix("side.png") + "3d.png"
        plot_flight_3d(traj, folder / name, title=title)
        drawn.append(name)
    return drawn


def _check_seed(seed: int) -> None:
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise RunError(f"--seed must be an integer in 0..{2**32 - 1:_}, got {seed!r}")


def _load_exported(folder: Path, backend: str) -> Any:
    """An exported controller (jsbsim-mxs export) in place of the SB3 model: no torch."""
    return load_policy(folder, backend)


def evaluate_run(run: Path, *, episodes: int = 1, deterministic: bool = True,
                 airspeed_noise: float | None = None, alpha_noise: float | None = None,
                 gamma_noise: float | None = None, seed: int = 0, policy: Path | None = None,
                 backend: str = "numpy", best: bool = False) -> dict[str, Any]:
    """Fly `episodes` episodes per manoeuvre (seeds seed, seed + 1, ...); write the first
    episode's CSV and figures, and eval/summary.json with success rate, terminal reward and
    end reasons. Start noise given here replaces the run's own (validated as the config is).
    With `policy` (an exported folder) that controller flies instead of the SB3 model, into
    eval_policy/, so the model's own eval/ stays beside it for comparison. With `best` the
    run's best_model.zip (the best of the evaluations during training) flies, into eval_best/."""
    run = Path(run)
    if isinstance(episodes, bool) or not isinstance(episodes, int) or not (
            1 <= episodes <= MAX_EPISODES):
        raise RunError(f"--episodes must be an integer in 1..{MAX_EPISODES:_}, got {episodes!r}")
    _check_seed(seed)
    runs.require_run(run)
    noise = {f"env.{k}": v for k, v in (("airspeed_noise", airspeed_noise),
                                         ("alpha_noise", alpha_noise),
                                         ("gamma_noise", gamma_noise)) if v is not None}
    cfg = _config(run, noise)
    if policy is not None and not deterministic:
        raise RunError(f"{policy}: an exported policy is deterministic; drop --stochastic")
    if policy is not None and best:
        raise RunError(f"{policy}: --policy flies an exported controller, --best the run's "
                       f"{runs.BEST_MODEL}; give one of them")
    model_name = runs.BEST_MODEL if best else runs.MODEL
    out = _eval_folder(run, "eval_policy" if policy is not None else
                       "eval_best" if best else runs.EVAL)
    model = (runs.load_model(run, model_name) if policy is None
             else _load_exported(Path(policy), backend))
    env = _make_env(run, model, cfg)
    names = list(env.manoeuvre_names)
    csv_names = ["output.csv" if i == 0 else f"{m}_output.csv" for i, m in enumerate(names)]
    plan = figure_plan(run, cfg, csv_names, names)
    for name in [*csv_names, "summary.json"]:
        check_output(out / name)
    _check_figures(out, plan)

    result: dict[str, Any] = {"deterministic": deterministic, "episodes": episodes, "seed": seed,
                              "model": model_name if policy is None else None,
                              "start_noise": {k: cfg.env[k] for k in (
                                  "airspeed_noise", "alpha_noise", "gamma_noise")},
                              "manoeuvres": {}}
    if not deterministic:  # sampled actions come from torch's generator: same seed, same run
        # heavy
        import torch

        torch.manual_seed(seed)
    if policy is not None:
        result["policy"] = {"folder": str(Path(policy).resolve()), "backend": backend}
    firsts = []
    for manoeuvre in names:
        summaries = []
        first_cols = None
        for ep in range(episodes):
            options = {"manoeuvre": manoeuvre} if env.multi else None
            cols, summary = fly_episode(model, env, seed=seed + ep, deterministic=deterministic,
                                        options=options)
            summaries.append(summary)
            if ep == 0:
                first_cols = cols
        firsts.append(first_cols)
        stats = aggregate(summaries)
        result["manoeuvres"][manoeuvre] = {
            "first_episode": summaries[0], **stats,
            "end_reasons": sorted(stats["end_reasons"]),
            "end_reason_fractions": stats["end_reasons"],
        }
    # Everything is flown: now write, CSVs and figures first, the summary last.
    for cols, csv_name, item, manoeuvre in zip(firsts, csv_names, plan, names, strict=True):
        trajectory.write_csv(out / csv_name, cols)
        result["manoeuvres"][manoeuvre]["first_episode"]["figures"] = _draw(cols, out, item, env)
    write_atomic(out / "summary.json", json.dumps(result, indent=2, sort_keys=True) + "\n")
    return result


def link_run(run: Path, sequence: list[str], *, seed: int = 0,
             best: bool = False) -> dict[str, Any]:
    """Fly the manoeuvres one after another, each from the state the last one ended in; with
    `best` the run's best_model.zip flies (a recipe's controller), into eval_best/."""
    run = Path(run)
    if not sequence:
        raise RunError("--sequence needs at least one manoeuvre, e.g. descent,hover")
    _check_seed(seed)
    runs.require_run(run)
    cfg = _config(run)
    out = _eval_folder(run, "eval_best" if best else runs.EVAL)
    env = _env_of(run, cfg)
    known = list(env.manoeuvre_names)
    unknown = [m for m in sequence if m not in known]
    if not env.multi:
        raise RunError(f"{run / runs.CONFIG}: link needs a multi-manoeuvre run (trained on "
                       f"several manoeuvres, env.manoeuvres); this one flies only {known[0]} "
                       "(fly it with `jsbsim-mxs evaluate`)")
    if unknown:
        raise RunError(f"{run / runs.CONFIG}: this run does not fly {', '.join(unknown)} (it "
                       f"flies {', '.join(known)}); give --sequence from those")
    name = "link_" + "_".join(sequence)
    plan = figure_plan(run, cfg, [f"{name}.csv"], known)
    for target in (f"{name}.csv", f"{name}.json"):
        check_output(out / target)
    _check_figures(out, plan)
    model = runs.load_model(run, runs.BEST_MODEL if best else runs.MODEL)
    _check_shapes(run, model, env)
    parts: list[dict[str, list]] = []
    summaries = []
    offset, t0, state = (0.0, 0.0), 0.0, None
    for i, manoeuvre in enumerate(sequence):
        options: dict[str, Any] = {"manoeuvre": manoeuvre}
        if state is not None:
            options["state"] = state
        cols, summary = fly_episode(model, env, seed=seed if i == 0 else None, options=options,
                                    t0=t0, offset=offset)
        cols["manoeuvre"] = [manoeuvre] * len(cols["time"])
        cols["segment"] = [i] * len(cols["time"])
        parts.append(cols)
        summaries.append(summary)
        if summary["diverged"] or not cols["time"]:
            break  # nothing sensible to carry on from
        s = env.sim.state()
        # Position is re-based at the switch (x' = x - x_T1); everything else carries on.
        offset = (cols["x"][-1], cols["z"][-1])
        t0 = cols["time"][-1]
        state = {"u": s[3], "w": s[5], "theta": env.sim.pitch, "q": s[11],
                 "elevator": env._elevator, "throttle": env._throttle}
    merged = {k: [v for p in parts for v in p[k]] for k in parts[0]}
    trajectory.write_csv(out / f"{name}.csv", merged)
    figures = _draw(merged, out, plan[0], env)
    result = {"sequence": sequence, "segments": summaries, "figures": figures,
              "csv": f"{name}.csv", "seed": seed,
              "model": runs.BEST_MODEL if best else runs.MODEL}
    write_atomic(out / f"{name}.json",
                 json.dumps(result, indent=2, sort_keys=True, default=_json_default) + "\n")
    return result


def _json_default(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    raise TypeError(type(v).__name__)


def redraw(run: Path) -> list[Path]:
    """Draw evaluate's and link's figures again from the CSVs in RUN/eval (same names, same
    titles); every destination is checked before anything is drawn."""
    run = Path(run)
    runs.require_run(run)
    cfg = _config(run)
    folder = _eval_folder(run)
    names = [p.name for p in sorted(folder.glob("*output.csv")) if p.is_file()] if (
        folder.is_dir()) else []
    names += [p.name for p in sorted(folder.glob("link_*.csv")) if p.is_file()] if (
        folder.is_dir()) else []
    if not names:
        raise RunError(f"{folder} has no output CSV; run `jsbsim-mxs evaluate {run}` first")
    env = _env_of(run, cfg)  # the manoeuvres' names and marks come from it
    plan = figure_plan(run, cfg, names, list(env.manoeuvre_names))
    _check_figures(folder, plan)
    trajectories = [trajectory.read_csv(folder / item["csv"]) for item in plan]
    written = []
    for traj, item in zip(trajectories, plan, strict=True):
        written += [folder / name for name in _draw(traj, folder, item, env)]
    return written
