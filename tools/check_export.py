"""How far an exported controller is from its SB3 model: open loop and closed loop.

Open loop: the largest |action - SB3 action| of each form (numpy, onnxruntime, C through ctypes)
over N observations, half from flights of the run (deterministic, then sampled actions, every
manoeuvre) and half random states (`jsbsim_mxs.deploy.export.random_observations`). Closed loop:
each form flies the deterministic episode of every manoeuvre from seed 0; prints the end reason, the
step count and the largest difference of any trajectory column from the SB3 flight.

    python tools/check_export.py RUN EXPORTED [--observations 10000] [--json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from jsbsim_mxs.deploy.export import observation_layout, random_observations
from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.evaluation.evaluate import fly_episode, load_model
from jsbsim_mxs.policy import load_policy
from jsbsim_mxs.training.train import load_run_config

BACKENDS = ("numpy", "onnxruntime", "c")


def flight_observations(model, env: MXSEnv, n: int) -> np.ndarray:
    seen: list[np.ndarray] = []
    seed = 0
    while len(seen) < n:
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            seen.append(obs)
            action, _ = model.predict(obs, deterministic=seed < len(env.manoeuvre_names))
            obs, _, terminated, truncated, _ = env.step(action)
            done = terminated or truncated
        seed += 1
    return np.array(seen[:n], np.float32)


def check(run: Path, folder: Path, n: int) -> dict:
    model = load_model(run)
    kwargs = load_run_config(run).env_kwargs()
    env = MXSEnv(**kwargs)
    obs = np.concatenate([flight_observations(model, env, n // 2),
                          random_observations(observation_layout(kwargs), n - n // 2, seed=7)])
    reference, _ = model.predict(obs, deterministic=True)
    policies = {b: load_policy(folder, b) for b in BACKENDS}
    result: dict = {"observations": int(obs.shape[0]), "open_loop_max_abs": {}, "closed_loop": {}}
    for backend, policy in policies.items():
        result["open_loop_max_abs"][backend] = float(np.abs(policy.act(obs) - reference).max())
    for manoeuvre in env.manoeuvre_names:
        options = {"manoeuvre": manoeuvre} if env.multi else None
        ref, ref_summary = fly_episode(model, env, seed=0, options=options)
        rows = {"sb3": {"end_reason": ref_summary["end_reason"], "steps": ref_summary["steps"]}}
        for backend, policy in policies.items():
            cols, summary = fly_episode(policy, env, seed=0, options=options)
            same_length = summary["steps"] == ref_summary["steps"]
            rows[backend] = {
                "end_reason": summary["end_reason"], "steps": summary["steps"],
                "max_abs_state_diff": float(max(
                    np.abs(np.asarray(cols[k]) - np.asarray(v)).max() for k, v in ref.items()))
                if same_length else None}
        result["closed_loop"][manoeuvre] = rows
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run")
    ap.add_argument("exported")
    ap.add_argument("--observations", type=int, default=10_000)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    r = check(Path(args.run), Path(args.exported), args.observations)
    if args.json:
        print(json.dumps(r, indent=2))
        return
    print(f"open loop, {r['observations']} observations: max |action - SB3| "
          + ", ".join(f"{b} {e:.1e}" for b, e in r["open_loop_max_abs"].items()))
    for manoeuvre, rows in r["closed_loop"].items():
        sb3 = rows.pop("sb3")
        print(f"closed loop, {manoeuvre}: SB3 ends by {sb3['end_reason']} after {sb3['steps']} "
              "steps; " + "; ".join(
                  f"{b} {v['end_reason']} {v['steps']}, max state diff "
                  + ("n/a" if v["max_abs_state_diff"] is None else
                     f"{v['max_abs_state_diff']:.1e}") for b, v in rows.items()))


if __name__ == "__main__":
    main()
