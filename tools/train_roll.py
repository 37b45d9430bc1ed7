"""Train PPO on the 6-DoF aileron roll (jsbsim_mxs/MXS6-v0, manoeuvre "roll"), fly it, draw it.

The published training settings (MANOEUVRES.md): SB3 PPO, MlpPolicy with 2 hidden layers of 64
units for policy and value, SB3 defaults otherwise, one environment, the published 15 m/s start.

  python tools/train_roll.py --seed 0 --steps 500000 --out runs/roll-s0   # train, evaluate
  python tools/train_roll.py --evaluate runs/roll-s0                     # fly and draw again
  python tools/train_roll.py --open-loop --out docs/figures/lateral      # no agent: full
                                                                         # aileron for 1.05 s

Writes OUT/model.zip, OUT/metadata.json (settings, versions, result) and OUT/eval/flight.csv,
OUT/eval/flight3d.png (ground track, side view, angles and surfaces). Long runs go through the
shared queue: flock /work/locks/train2.lock python tools/train_roll.py ...
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

import jsbsim_mxs
from jsbsim_mxs.env6 import MXS6Env
from jsbsim_mxs.plots3d import REQUIRED, plot_flight_3d

COLUMNS = (*REQUIRED, "reward")


def fly(env: MXS6Env, policy, seed: int = 0) -> tuple[dict[str, list[float]], dict]:
    """One deterministic episode; `policy(obs) -> action`."""
    obs, _ = env.reset(seed=seed)
    fdm = env.sim.fdm
    rec: dict[str, list[float]] = {c: [] for c in COLUMNS}
    total, info, done = 0.0, {}, False
    while not done:
        obs, reward, term, trunc, info = env.step(policy(obs))
        total += reward
        done = term or trunc
        s = env.sim.state()
        for key, value in (("time", env.sim.time), ("x", s[0]), ("y", s[1]), ("z", s[2]),
                           ("phi", fdm["attitude/phi-rad"]), ("theta", fdm["attitude/theta-rad"]),
                           ("psi", fdm["attitude/psi-rad"]), ("p", s[10]), ("r", s[12]),
                           ("beta", env.sim.beta), ("aileron", info["aileron"]),
                           ("rudder", info["rudder"]), ("elevator", info["elevator"]),
                           ("reward", reward)):
            rec[key].append(float(value))
    result = {"reward": total, "steps": info["steps"], "end_reason": info["end_reason"],
              "success": bool(info["success"]), "turned_deg": math.degrees(
                  info["terms"].get("turned", float("nan"))) if info["terms"] else None}
    return rec, result


def write_flight(folder: Path, rec: dict[str, list[float]], title: str) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    with (folder / "flight.csv").open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(COLUMNS)
        w.writerows(zip(*(rec[c] for c in COLUMNS), strict=True))
    plot_flight_3d(rec, folder / "flight3d.png", title)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=int, default=500_000)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--evaluate", type=Path, metavar="RUN", help="re-fly a trained run")
    ap.add_argument("--open-loop", action="store_true",
                    help="fly full right aileron for 1.05 s at trim, no agent")
    ap.add_argument("--n-steps", type=int, default=2048, help="PPO rollout length (2048)")
    args = ap.parse_args(argv)
    env = MXS6Env("roll")
    if args.open_loop:
        out = args.out or Path("docs/figures/lateral")
        trim = env._trim
        steps = iter(range(10**6))

        def policy(_obs):
            i = next(steps)
            return np.array([0.0, trim[2], math.radians(30.0) if i < 105 else 0.0, 0.0],
                            np.float32)

        rec, result = fly(env, policy)
        plot_flight_3d(rec, out / "roll_open_loop.png",
                       f"Open-loop full aileron for 1.05 s: {result['end_reason']}, reward "
                       f"{result['reward']:.1f}")
        print(json.dumps(result))
        return 0
    from stable_baselines3 import PPO

    if args.evaluate:
        run = args.evaluate
        model = PPO.load(run / "model.zip", device="cpu")
    else:
        if args.out is None:
            ap.error("--out is required for training")
        run = args.out
        run.mkdir(parents=True, exist_ok=True)
        import torch
        from stable_baselines3.common.monitor import Monitor

        train_env = Monitor(MXS6Env("roll"))
        train_env.reset(seed=args.seed)
        model = PPO("MlpPolicy", train_env, seed=args.seed, n_steps=args.n_steps, verbose=0,
                    device="cpu", policy_kwargs={"net_arch": {"pi": [64, 64], "vf": [64, 64]},
                                                 "activation_fn": torch.nn.Tanh})
        t0 = time.time()
        model.learn(total_timesteps=args.steps, progress_bar=sys.stderr.isatty())
        model.save(run / "model.zip")
        seconds = time.time() - t0
    rec, result = fly(env, lambda o: model.predict(o, deterministic=True)[0])
    write_flight(run / "eval", rec, f"{run.name}: {result['end_reason']}, reward "
                                    f"{result['reward']:.1f}")
    if not args.evaluate:
        meta = {"env": "jsbsim_mxs/MXS6-v0", "manoeuvre": "roll", "seed": args.seed,
                "timesteps": args.steps, "n_steps": args.n_steps, "seconds": seconds,
                "jsbsim_mxs": jsbsim_mxs.__version__, "result": result,
                "command": " ".join(sys.argv)}
        (run / "metadata.json").write_text(json.dumps(meta, indent=1) + "\n")
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
