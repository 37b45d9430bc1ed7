"""`jsbsim-mxs bench`: how fast JSBSim, the wrapper and the environment run (not a test)."""

from __future__ import annotations

import time

import numpy as np

from . import physics


def _raw_frames_per_s(seconds: float) -> float:
    from .sim import Simulator, Start

    sim = Simulator()
    sim.reset(Start(15.0, 0.54, 0.036, elevator=-0.068, throttle=0.243))
    run = sim.fdm.run
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(1000):
            run()
        n += 1000
        sim.reset(Start(15.0, 0.54, 0.036, elevator=-0.068, throttle=0.243))
    return n / (time.perf_counter() - t0)


def _env_steps_per_s(seconds: float) -> tuple[float, float]:
    from .env import MXSEnv

    env = MXSEnv("descent")
    rng = np.random.default_rng(0)
    actions = [np.array(a, dtype=np.float32) for a in
               rng.uniform(env.action_space.low, env.action_space.high, size=(4096, 2))]
    env.reset(seed=0)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            _, _, term, trunc, _ = env.step(a)
            if term or trunc:
                env.reset()
        n += len(actions)
    steps = n / (time.perf_counter() - t0)
    t0 = time.perf_counter()
    for _ in range(2000):
        env.reset()
    reset_us = (time.perf_counter() - t0) / 2000 * 1e6
    return steps, reset_us


def _async_steps_per_s(seconds: float) -> float:
    import gymnasium as gym

    import jsbsim_mxs  # noqa: F401 - registers the environment in the subprocesses too

    envs = gym.vector.AsyncVectorEnv([lambda: gym.make("jsbsim_mxs:jsbsim_mxs/MXS-v0")] * 2)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    low, high = envs.single_action_space.low, envs.single_action_space.high
    actions = rng.uniform(low, high, size=(1024, 2, 2)).astype(np.float32)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for a in actions:
            envs.step(a)
        n += 2 * len(actions)
    rate = n / (time.perf_counter() - t0)
    envs.close()
    return rate


def run(seconds: float = 3.0) -> dict[str, float]:
    raw = _raw_frames_per_s(seconds)
    steps, reset_us = _env_steps_per_s(seconds)
    frames = physics.FRAMES_PER_STEP
    return {
        "raw_frames_per_s": round(raw, 1),
        "frames_per_step": frames,
        "jsbsim_dt_s": physics.JSBSIM_DT,
        "env_steps_per_s": round(steps, 1),
        "overhead": round((frames / raw) / (1.0 / steps), 3),
        "reset_us": round(reset_us, 1),
        "async2_env_steps_per_s": round(_async_steps_per_s(seconds), 1),
    }
