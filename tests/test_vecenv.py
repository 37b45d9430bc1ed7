"""BatchVecEnv steps like SB3's DummyVecEnv, without deep copies, and hands out its own dicts."""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.training.vecenv import BatchVecEnv


def _venv(cls):
    # Short episodes, so the run crosses many auto-resets.
    venv = cls([lambda: Monitor(MXSEnv("climb", max_steps=40)) for _ in range(3)])
    venv.seed(7)
    return venv


def test_batch_vec_env_steps_like_dummy_vec_env() -> None:
    ours, sb3 = _venv(BatchVecEnv), _venv(DummyVecEnv)
    assert np.array_equal(ours.reset(), sb3.reset())
    actions = np.random.default_rng(0).uniform(-1, 1, (130, 3, 2)).astype(np.float32)
    ends = 0
    for a in actions:
        (o1, r1, d1, i1), (o2, r2, d2, i2) = ours.step(a), sb3.step(a)
        assert np.array_equal(o1, o2) and np.array_equal(r1, r2) and np.array_equal(d1, d2)
        for x, y in zip(i1, i2, strict=True):
            assert x.keys() == y.keys()
            for k in x:
                if isinstance(x[k], np.ndarray):
                    assert np.array_equal(x[k], y[k]), k
                elif k != "episode":  # Monitor's episode times differ
                    assert x[k] == y[k] or x[k] != x[k], k
        ends += int(d1.sum())
    assert ends >= 9


def test_batch_vec_env_returns_fresh_objects() -> None:
    venv = _venv(BatchVecEnv)
    venv.reset()
    a = np.zeros((3, 2), np.float32)
    obs, _, _, infos = venv.step(a)
    obs[:] = 99.0
    infos[0]["steps"] = -1
    infos[0]["terms"]["marker"] = 1.0
    obs2, _, _, infos2 = venv.step(a)
    assert not np.any(obs2 == 99.0)
    assert infos2[0]["steps"] == 2 and "marker" not in infos2[0]["terms"]
