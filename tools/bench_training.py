"""Training speed: the published path, the fast path and the null-env floor, as ratios.

Trains SB3 PPO the way `jsbsim-mxs train` does (the project's vec env, Monitor and model
builder, run E's settings, the reproducible kernels, one torch thread) for --steps steps in four
configurations, interleaved over --trials trials, each from a fresh model:

  published   n_envs 1, n_steps 2048, minibatch 64 (preset E as published)
  fast        n_envs N (--fast-envs), n_steps 2048/N (the same 2048 steps per update),
              minibatch B (--fast-batch); the package's BatchVecEnv
  null ...    the same two on an env of the same spaces whose steps cost nothing (the floor:
              SB3's own loop)

and prints steps/s (medians over trials; by wall clock and by the process's CPU time, which is
steadier on a shared machine) and the ratios fast/published and each path to its floor. Then
what is left to gain below SB3: the cost of the vec env + Monitor over stepping the N envs in
a plain loop, and the cost of one evaluation during training (`train.eval_during_episodes`
deterministic episodes) against the training time between two (`train.eval_every` steps at the
fast path's speed); and JSBSim's own time per step (Simulator.step) inside a fast-path training and
in a plain loop, with the ceiling it leaves: the fast path's rate and ratio if everything but
JSBSim cost nothing above SB3's floor. Prints JSON. Pin it to one core:

    taskset -c 1 python tools/bench_training.py [--steps 16384] [--trials 3] [--fast-envs 8]
        [--fast-batch 256] [--machine-kernels]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np

from jsbsim_mxs.training import kernels
from jsbsim_mxs.usage import run_tool


def _null_env(spaces_from):
    import gymnasium as gym

    class Null(gym.Env):
        """The MXS2 env's spaces, zero observations and rewards, episodes of 200 steps."""

        observation_space = spaces_from.observation_space
        action_space = spaces_from.action_space

        def __init__(self) -> None:
            self._obs = np.zeros(self.observation_space.shape, np.float32)
            self._n = 0

        def reset(self, *, seed=None, options=None):
            super().reset(seed=seed)
            self._n = 0
            return self._obs.copy(), {}

        def step(self, action):
            self._n += 1
            return self._obs.copy(), 0.0, False, self._n >= 200, {}

    return Null


def _config(n_envs: int, batch: int):
    from jsbsim_mxs.training.config import load_preset

    return load_preset("E").with_overrides({
        "train.n_envs": n_envs, "ppo.n_steps": 2048 // n_envs, "ppo.batch_size": batch})


def _venv(cfg, null: bool):
    from stable_baselines3.common.monitor import Monitor

    from jsbsim_mxs.training.train import make_vec_env
    from jsbsim_mxs.training.vecenv import BatchVecEnv

    if not null:
        return make_vec_env(cfg, 0)
    cls = _null_env(cfg.make_env())
    venv = BatchVecEnv([lambda: Monitor(cls()) for _ in range(int(cfg.train["n_envs"]))])
    venv.seed(0)
    return venv


def _learn(cfg, null: bool, steps: int) -> tuple[float, float, object]:
    from jsbsim_mxs.training.algorithms import build_model

    model = build_model(cfg.algo, _venv(cfg, null), cfg.algo_kwargs(), seed=0,
                        tensorboard_log=None)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return model.num_timesteps / wall, model.num_timesteps / cpu, model


def _vec_overhead(cfg, steps: int = 300, reps: int = 5) -> dict[str, float]:
    """Env steps/s of the N envs through the training vec env + Monitor and in a plain loop (best of
    `reps`, CPU time)."""
    from jsbsim_mxs.training.train import make_vec_env

    n = int(cfg.train["n_envs"])
    venv = make_vec_env(cfg, 0)
    venv.reset()
    envs = [cfg.make_env() for _ in range(n)]
    for i, env in enumerate(envs):
        env.reset(seed=i)
    actions = np.random.default_rng(0).uniform(
        -1, 1, (steps, n, *venv.action_space.shape)).astype(np.float32)
    vec, loop = [], []
    for _ in range(reps):
        c0 = time.process_time()
        for a in actions:
            venv.step(a)
        vec.append(time.process_time() - c0)
        c0 = time.process_time()
        for a in actions:
            for env, ai in zip(envs, a, strict=True):
                _, _, term, trunc, _ = env.step(ai)
                if term or trunc:
                    env.reset()
        loop.append(time.process_time() - c0)
    venv.close()
    v, p = steps * n / min(vec), steps * n / min(loop)
    return {"vec_env_steps_per_s": round(v), "plain_loop_steps_per_s": round(p),
            "vec_env_overhead": round(1 - v / p, 3)}


def _simulator_share(cfg, steps: int) -> dict[str, float]:
    """JSBSim's own cost per env step (Simulator.step, CPU time) inside a fast-path training
    and in a plain loop of the same envs, where the caches stay warm."""
    from jsbsim_mxs.flight.sim import Simulator

    spent = [0.0, 0]
    step = Simulator.step

    def timed(self: Simulator) -> list[float]:  # Simulator.step, timed
        c0 = time.process_time()
        out = step(self)
        spent[0] += time.process_time() - c0
        spent[1] += 1
        return out

    Simulator.step = timed
    try:
        _learn(cfg, False, steps)
        in_training = spent[0] / spent[1]
        spent[:] = [0.0, 0]
        env = cfg.make_env()
        env.reset(seed=0)
        rng = np.random.default_rng(0)
        for a in rng.uniform(-1, 1, (2000, *env.action_space.shape)).astype(np.float32):
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        alone = spent[0] / spent[1]
    finally:
        Simulator.step = step
    return {"us_per_step_in_training": round(1e6 * in_training, 1),
            "us_per_step_alone": round(1e6 * alone, 1)}


def _eval_cost(cfg, model, fast_steps_per_s: float) -> dict[str, float]:
    from jsbsim_mxs.envs.episodes import evaluate_policy

    episodes, every = int(cfg.train["eval_during_episodes"]), int(cfg.train["eval_every"])
    env = cfg.make_env()
    t0 = time.perf_counter()
    evaluate_policy(model, env, episodes=episodes, seed=0)
    wall = time.perf_counter() - t0
    between = every / fast_steps_per_s
    return {"episodes": episodes, "eval_every": every, "evaluation_s": round(wall, 3),
            "training_between_s": round(between, 2),
            "share_of_training": round(wall / (wall + between), 3)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=16_384)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--fast-envs", type=int, default=8)
    ap.add_argument("--fast-batch", type=int, default=256)
    ap.add_argument("--machine-kernels", action="store_true",
                    help="the machine's fastest kernels instead of the reproducible ones")
    args = ap.parse_args()
    if 2048 % args.fast_envs:
        ap.error(f"--fast-envs must divide 2048, got {args.fast_envs}")
    chosen = kernels.apply(not args.machine_kernels)
    paths = {"published": (_config(1, 64), False),
             "fast": (_config(args.fast_envs, args.fast_batch), False),
             "null published": (_config(1, 64), True),
             "null fast": (_config(args.fast_envs, args.fast_batch), True)}
    wall: dict[str, list[float]] = {k: [] for k in paths}
    cpu: dict[str, list[float]] = {k: [] for k in paths}
    fast_model = None
    for _ in range(args.trials):
        for name, (cfg, null) in paths.items():
            w, c, model = _learn(cfg, null, args.steps)
            wall[name].append(w)
            cpu[name].append(c)
            if name == "fast":
                fast_model = model
    med = {k: statistics.median(v) for k, v in wall.items()}
    cmed = {k: statistics.median(v) for k, v in cpu.items()}

    def ratios(m: dict[str, float]) -> dict[str, float]:
        return {"fast / published": round(m["fast"] / m["published"], 2),
                "published / null published": round(m["published"] / m["null published"], 3),
                "fast / null fast": round(m["fast"] / m["null fast"], 3)}

    fast_cfg = paths["fast"][0]
    out = {
        "steps": args.steps, "trials": args.trials, "kernels": chosen,
        "fast": {"n_envs": args.fast_envs, "n_steps": 2048 // args.fast_envs,
                 "batch_size": args.fast_batch},
        "steps_per_s": {k: round(v) for k, v in med.items()},
        "steps_per_s_trials": {k: [round(x) for x in v] for k, v in wall.items()},
        "ratios": ratios(med),
        "cpu_steps_per_s": {k: round(v) for k, v in cmed.items()},
        "cpu_ratios": ratios(cmed),
        "vec_env": _vec_overhead(fast_cfg),
        "simulator": _simulator_share(fast_cfg, args.steps),
        "evaluation": _eval_cost(fast_cfg, fast_model, med["fast"]),
    }
    # The fast path if everything but JSBSim cost nothing above SB3's floor: the ceiling that
    # JSBSim's own time (as it runs inside training) leaves for the ratio.
    ceiling = 1.0 / (1.0 / cmed["null fast"] + 1e-6 * out["simulator"]["us_per_step_in_training"])
    out["simulator"]["fast_ceiling_steps_per_s"] = round(ceiling)
    out["simulator"]["fast_ceiling_ratio"] = round(ceiling / cmed["published"], 2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    sys.exit(run_tool(main))
