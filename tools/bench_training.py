"""Training-speed benchmark: how much the MXS2 simulator adds to PPO's own cost.

Runs SB3 PPO (MlpPolicy, defaults, one torch thread) for the same number of steps on the MXS2
environment (climb, run E's settings) and on a trivial environment with identical spaces whose
steps cost nothing, in one process, and prints both wall times and their ratio (goal <= 1.25).
Then steps/s of PPO on the MXS2 env with --n-envs 1, 2, 4 under SB3's DummyVecEnv and
SubprocVecEnv. Prints JSON. Usage:

    python tools/bench_training.py [--steps 100000] [--vec-steps 20480]
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import jsbsim_mxs  # noqa: F401 - registers the environment

ENV_ID = "jsbsim_mxs:jsbsim_mxs/MXS-v0"
KWARGS = {"manoeuvre": "climb", "reduced_observation": True}


class Trivial(gym.Env):
    """The MXS2 env's spaces, zero observations, zero reward, episodes of 200 steps."""

    def __init__(self) -> None:
        probe = gym.make(ENV_ID, **KWARGS)
        self.observation_space = probe.observation_space
        self.action_space = probe.action_space
        probe.close()
        self._obs = np.zeros(self.observation_space.shape, np.float32)
        self._n = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._n = 0
        return self._obs.copy(), {}

    def step(self, action):
        self._n += 1
        return self._obs.copy(), 0.0, False, self._n >= 200, {}


def timed_learn(env, steps: int) -> tuple[float, int]:
    """Wall time and steps actually taken (whole rollouts: n_steps x n_envs each)."""
    model = PPO("MlpPolicy", env, seed=0, device="cpu")
    t0 = time.perf_counter()
    model.learn(steps)
    return time.perf_counter() - t0, model.num_timesteps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=100_000)
    ap.add_argument("--vec-steps", type=int, default=20_480)
    args = ap.parse_args()
    torch.set_num_threads(1)
    mxs, done = timed_learn(gym.make(ENV_ID, **KWARGS), args.steps)
    trivial, _ = timed_learn(Trivial(), args.steps)
    out: dict[str, object] = {
        "steps": args.steps, "mxs_wall_s": round(mxs, 2), "trivial_wall_s": round(trivial, 2),
        "ratio": round(mxs / trivial, 3), "mxs_steps_per_s": round(done / mxs, 1),
        "vec_env_steps_per_s": {},
    }
    for cls in (DummyVecEnv, SubprocVecEnv):
        for n in (1, 2, 4):
            venv = make_vec_env(ENV_ID, n_envs=n, env_kwargs=KWARGS, vec_env_cls=cls, seed=0)
            wall, done = timed_learn(venv, args.vec_steps)
            venv.close()
            out["vec_env_steps_per_s"][f"{cls.__name__}-{n}"] = round(done / wall, 1)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
