"""Evaluate a trained run: fly it, write the trajectory, a summary and figures; link manoeuvres."""

from __future__ import annotations

import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from .train import RunError, load_run_config

STATE_COLS = ("x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw", "p", "q", "r")


def load_model(run: Path):
    from stable_baselines3 import PPO

    path = run / "model.zip"
    if not path.is_file():
        raise RunError(f"{path}: no trained model (is the run finished? `jsbsim-mxs train "
                       f"--resume {run}` continues it)")
    try:
        return PPO.load(path, device="cpu")
    except (zipfile.BadZipFile, ValueError, KeyError, EOFError, RuntimeError, OSError) as exc:
        raise RunError(f"{path}: not a readable PPO model ({type(exc).__name__})") from None


def _make_env(run: Path, model: Any, **overrides: Any):
    from .env import MXSEnv

    kwargs = {**load_run_config(run).env_kwargs(), **overrides}
    env = MXSEnv(**kwargs)
    if model.observation_space.shape != env.observation_space.shape:
        raise RunError(f"{run / 'model.zip'}: observation has {model.observation_space.shape} "
                       f"elements but {run / 'config.toml'} makes {env.observation_space.shape}: "
                       "model and config do not belong together")
    return env


def fly_episode(model: Any, env: Any, *, seed: int | None = 0, deterministic: bool = True,
                options: dict[str, Any] | None = None, t0: float = 0.0,
                offset: tuple[float, float] = (0.0, 0.0)) -> tuple[dict[str, list], dict]:
    """One episode; columns in the trajectory format (time from t0, position + offset)."""
    obs, info = env.reset(seed=seed, options=options)
    cols: dict[str, list] = {k: [] for k in ("time", *STATE_COLS, "alpha", "airspeed",
                                             "elevator", "throttle", "pitch", "reward")}
    total, n, done = 0.0, 0, False
    while not done:
        action, _ = model.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        n += 1
        s = env.sim.state()
        s[0] += offset[0]
        s[2] += offset[1]
        cols["time"].append(round(t0 + n * 0.01, 10))
        for name, v in zip(STATE_COLS, s, strict=True):
            cols[name].append(float(v))
        for name in ("alpha", "airspeed", "elevator", "throttle", "pitch"):
            cols[name].append(float(info[name]))
        cols["reward"].append(float(reward))
        total += reward
        done = terminated or truncated
    last = {k: cols[k][-1] for k in ("x", "z", "u", "w")}
    summary = {
        "manoeuvre": info["manoeuvre"], "steps": n, "end_reason": info["end_reason"],
        "terminated": bool(terminated), "diverged": bool(info["diverged"]),
        "success": bool(info["success"]),
        "terminal_reward": float(cols["reward"][-1]), "episode_reward": float(total),
        "final_state": {**last, "pitch_deg": math.degrees(cols["pitch"][-1]),
                        "alpha_deg": math.degrees(cols["alpha"][-1]),
                        "airspeed": cols["airspeed"][-1]},
    }
    z_end = cols["z"][-1] - offset[1]
    if info["manoeuvre"] == "hover":
        summary["height_gained_m"] = -z_end
    elif info["manoeuvre"] == "descent":
        summary["drop_m"] = z_end
    elif info["manoeuvre"] == "turnaround":
        summary["steps_taken"] = n
    return cols, summary


def _figures(cols: dict[str, list], folder: Path, stem: str, title: str,
             waypoints: Any = None) -> list[str]:
    from .plots import plot_side_view, plot_traces

    traj = {k: np.asarray(v) for k, v in cols.items()}
    side = plot_side_view(traj, folder / f"{stem}side.png", title=title,
                          waypoints=list(waypoints) if waypoints else None)
    traces = plot_traces(traj, folder / f"{stem}traces.png", title=title)
    return [side.name, traces.name]


def evaluate_run(run: Path, *, episodes: int = 1, deterministic: bool = True,
                 airspeed_noise: float | None = None, gamma_noise: float | None = None,
                 seed: int = 0) -> dict[str, Any]:
    """Write eval/output*.csv, eval/summary.json and figures; return the summary."""
    from . import trajectory

    run = Path(run)
    model = load_model(run)
    overrides = {k: v for k, v in (("airspeed_noise", airspeed_noise),
                                   ("gamma_noise", gamma_noise)) if v is not None}
    env = _make_env(run, model, **overrides)
    out = run / "eval"
    out.mkdir(exist_ok=True)
    cfg = load_run_config(run)
    result: dict[str, Any] = {"deterministic": deterministic, "episodes": episodes,
                              "manoeuvres": {}}
    for m_index, manoeuvre in enumerate(env.manoeuvre_names):
        summaries = []
        for ep in range(episodes):
            options = {"manoeuvre": manoeuvre} if env.multi else None
            cols, summary = fly_episode(model, env, seed=seed + ep, deterministic=deterministic,
                                        options=options)
            summaries.append(summary)
            if ep == 0:
                stem = "" if m_index == 0 else f"{manoeuvre}_"
                trajectory.write_csv(out / f"{stem}output.csv", cols)
                summary["figures"] = _figures(cols, out, stem, f"{cfg.description} — {manoeuvre}",
                                              waypoints=getattr(env.rewards[manoeuvre],
                                                                "waypoints", None))
        rewards = np.array([s["terminal_reward"] for s in summaries])
        result["manoeuvres"][manoeuvre] = {
            "first_episode": summaries[0], "terminal_reward_mean": float(rewards.mean()),
            "terminal_reward_std": float(rewards.std()),
            "success_rate": sum(s["success"] for s in summaries) / len(summaries),
            "end_reasons": sorted({s["end_reason"] for s in summaries}),
        }
    (out / "summary.json").write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    return result


def link_run(run: Path, sequence: list[str], *, seed: int = 0) -> dict[str, Any]:
    """Fly the manoeuvres one after another, each from the state the last one ended in."""
    from . import trajectory

    run = Path(run)
    model = load_model(run)
    env = _make_env(run, model)
    unknown = [m for m in sequence if m not in env.manoeuvre_names]
    if not env.multi or unknown:
        raise RunError(f"{run / 'config.toml'}: link needs a multi-manoeuvre run that knows "
                       f"{', '.join(sequence)}; this one flies {', '.join(env.manoeuvre_names)}")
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
        s = env.sim.state()
        # Position is re-based at the switch (x' = x - x_T1); everything else carries on.
        offset = (cols["x"][-1], cols["z"][-1])
        t0 = cols["time"][-1]
        state = {"u": s[3], "w": s[5], "theta": env.sim.pitch, "q": s[11],
                 "elevator": env._elevator, "throttle": env._throttle}
    merged = {k: [v for p in parts for v in p[k]] for k in parts[0]}
    out = run / "eval"
    out.mkdir(exist_ok=True)
    name = "link_" + "_".join(sequence)
    trajectory.write_csv(out / f"{name}.csv", merged)
    figures = _figures(merged, out, f"{name}_", f"Linked: {' then '.join(sequence)}")
    result = {"sequence": sequence, "segments": summaries, "figures": figures,
              "csv": f"{name}.csv"}
    (out / f"{name}.json").write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
    return result
