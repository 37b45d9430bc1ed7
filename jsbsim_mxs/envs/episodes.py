"""Flying a policy through the environment: one episode as a trajectory, or a scored evaluation.

Shared by evaluation after training (`jsbsim_mxs.evaluation.evaluate`) and evaluation during
training (`jsbsim_mxs.training.train`). Nothing here touches a global random generator: actions come
from the policy's deterministic mode (or its own sampling when asked), starts from the env's seeded
generator, so evaluating during training leaves the training run exactly as it would be without.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..aero import physics

STATE_COLS = ("x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw", "p", "q", "r")
# Extra columns of a 6-DoF flight: Euler angles (rad), sideslip and the lateral surfaces (rad).
LATERAL_COLS = ("phi", "theta", "psi", "beta", "aileron", "rudder")


def fly_episode(model: Any, env: Any, *, seed: int | None = 0, deterministic: bool = True,
                options: dict[str, Any] | None = None, t0: float = 0.0,
                offset: tuple[float, float] = (0.0, 0.0)) -> tuple[dict[str, list], dict]:
    """One episode; columns in the trajectory format (time from t0, position + offset)."""
    obs, info = env.reset(seed=seed, options=options)
    cols: dict[str, list] = {k: [] for k in ("time", *STATE_COLS, "alpha", "airspeed",
                                             "elevator", "throttle", "pitch", "reward")}
    lateral = bool(getattr(env.unwrapped, "lateral", False))
    if lateral:  # the 6-DoF env: what the 3-D figure draws (jsbsim_mxs.plots.plots3d)
        cols.update({k: [] for k in LATERAL_COLS})
    total, n, done = 0.0, 0, False
    terminated = False
    while not done:
        action, _ = model.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        n += 1
        s = env.unwrapped.sim.state()
        s[0] += offset[0]
        s[2] += offset[1]
        cols["time"].append(round(t0 + n * physics.CONTROL_DT, 10))
        for name, v in zip(STATE_COLS, s, strict=True):
            cols[name].append(float(v))
        for name in ("alpha", "airspeed", "elevator", "throttle", "pitch"):
            cols[name].append(float(info[name]))
        cols["reward"].append(float(reward))
        if lateral:
            fdm = env.unwrapped.sim.fdm
            for name in ("phi", "theta", "psi"):
                cols[name].append(float(fdm[f"attitude/{name}-rad"]))
            for name in ("beta", "aileron", "rudder"):
                cols[name].append(float(info[name]))
        total += reward
        done = terminated or truncated
    if info["diverged"]:
        # The env reports NaN air data on a diverged step; the CSV holds finite numbers only,
        # so that row is dropped (the summary says the flight diverged).
        for v in cols.values():
            v.pop()
    last = {k: (cols[k][-1] if cols[k] else math.nan) for k in ("x", "z", "u", "w")}
    summary = {
        "manoeuvre": info["manoeuvre"], "steps": n, "end_reason": info["end_reason"],
        "terminated": bool(terminated), "diverged": bool(info["diverged"]),
        "success": bool(info.get("success", False)), "missed": info.get("missed"),
        "terms": {k: float(v) for k, v in info.get("terms", {}).items()},  # the reward's terms
        "terminal_reward": float(reward), "episode_reward": float(total),
        "final_state": {**last,
                        "pitch_deg": math.degrees(cols["pitch"][-1]) if n else math.nan,
                        "alpha_deg": math.degrees(cols["alpha"][-1]) if n else math.nan,
                        "airspeed": cols["airspeed"][-1] if cols["airspeed"] else math.nan},
    }
    z_end = (cols["z"][-1] - offset[1]) if cols["z"] else math.nan
    if info["manoeuvre"] == "hover":
        summary["height_gained_m"] = -z_end
    elif info["manoeuvre"] == "descent":
        summary["drop_m"] = z_end
    elif info["manoeuvre"] == "turnaround":
        summary["steps_taken"] = n
    return cols, summary


def score_episode(policy: Any, env: Any, *, seed: int, options: dict[str, Any] | None,
                  deterministic: bool = True) -> dict[str, Any]:
    """One episode reduced to what an evaluation scores (no trajectory kept)."""
    obs, _ = env.reset(seed=seed, options=options)
    total, n, done = 0.0, 0, False
    reward, info = 0.0, {}
    while not done:
        action, _ = policy.predict(obs, deterministic=deterministic)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        n += 1
        done = terminated or truncated
    return {"manoeuvre": info["manoeuvre"], "steps": n, "end_reason": info["end_reason"],
            "success": bool(info.get("success", False)), "missed": info.get("missed"),
            "terminal_reward": float(reward), "episode_reward": float(total)}


def aggregate(episodes: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate, terminal and episode reward, the fraction ending by each reason, and of
    the episodes that broke no limit yet failed the success test, the fraction by what failed."""
    terminal = np.array([e["terminal_reward"] for e in episodes], dtype=float)
    reasons: dict[str, float] = {}
    missed: dict[str, float] = {}
    for e in episodes:
        reasons[str(e["end_reason"])] = reasons.get(str(e["end_reason"]), 0.0) + 1.0
        if e.get("missed"):
            missed[e["missed"]] = missed.get(e["missed"], 0.0) + 1.0
    n = len(episodes)
    return {
        "episodes": n,
        "success_rate": sum(e["success"] for e in episodes) / n,
        "terminal_reward_mean": float(terminal.mean()),
        "terminal_reward_std": float(terminal.std()),
        "episode_reward_mean": float(np.mean([e["episode_reward"] for e in episodes])),
        "steps_mean": float(np.mean([e["steps"] for e in episodes])),
        "end_reasons": {k: v / n for k, v in sorted(reasons.items())},
        "missed": {k: v / n for k, v in sorted(missed.items())},
    }


def evaluate_policy(policy: Any, env: Any, *, episodes: int, seed: int = 0,
                    deterministic: bool = True) -> dict[str, dict[str, Any]]:
    """`episodes` episodes of each of the env's manoeuvres (seeds seed, seed + 1, ...), scored.

    With several manoeuvres the result also has "all": the mean over manoeuvres of each number.
    """
    base = env.unwrapped
    names = list(base.manoeuvre_names)
    out: dict[str, dict[str, Any]] = {}
    for name in names:
        options = {"manoeuvre": name} if base.multi else None
        eps = [score_episode(policy, env, seed=seed + i, options=options,
                             deterministic=deterministic) for i in range(episodes)]
        out[name] = aggregate(eps)
    if len(names) > 1:
        keys = ("success_rate", "terminal_reward_mean", "terminal_reward_std",
                "episode_reward_mean", "steps_mean")
        allr = {k: float(np.mean([out[m][k] for m in names])) for k in keys}
        reasons: dict[str, float] = {}
        for m in names:
            for r, f in out[m]["end_reasons"].items():
                reasons[r] = reasons.get(r, 0.0) + f / len(names)
        out["all"] = {"episodes": episodes * len(names), **allr,
                      "end_reasons": dict(sorted(reasons.items()))}
    return out


def headline(result: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The numbers that rank evaluations: the "all" entry, or the single manoeuvre's."""
    return result.get("all") or next(iter(result.values()))


def all_succeeded(rows: dict[Any, Any]) -> bool:
    """The success test of an evaluation: every episode of every manoeuvre it flew succeeded.

    `rows` maps manoeuvre to its numbers (an evaluation result or evaluations.csv's rows); the
    "all" summary is skipped, it averages the others."""
    rates = [float(r["success_rate"]) for name, r in rows.items() if name != "all"]
    return bool(rates) and all(x >= 1.0 for x in rates)
