"""The training envs of one process, stepped together: SB3's DummyVecEnv without its deep copies.

SB3's `DummyVecEnv.step_wait` returns `copy.deepcopy` of every env's info dict and of its
observation buffer on every step, protection against envs that reuse those objects. This
package's envs build a new info dict (and new nested values) on every step, so a shallow copy of
each dict keeps the caller's view exactly as it was; the deep copy took about a tenth of the
fast path's time (cProfile of tools/bench_training.py's fast path). Everything else
(auto-reset, `terminal_observation`, `TimeLimit.truncated`, seeding) is DummyVecEnv's own.

An env given to it must not change an info dict, or a value inside one, after returning it: the
contract the package's envs keep, and the one a subclass of `jsbsim_mxs.envs.env.MXSEnv` inherits.
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn
from stable_baselines3.common.vec_env.util import dict_to_obs


class BatchVecEnv(DummyVecEnv):
    """DummyVecEnv whose steps copy the observation buffer and each info dict shallowly."""

    def step_wait(self) -> VecEnvStepReturn:
        for i, env in enumerate(self.envs):
            obs, self.buf_rews[i], terminated, truncated, info = env.step(self.actions[i])
            info = dict(info)
            self.buf_dones[i] = terminated or truncated
            info["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[i]:
                info["terminal_observation"] = obs
                obs, self.reset_infos[i] = env.reset()
            self.buf_infos[i] = info
            self._save_obs(i, obs)
        return (self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones),
                list(self.buf_infos))

    def _obs_from_buf(self) -> VecEnvObs:
        return dict_to_obs(self.observation_space, {k: v.copy() for k, v in self.buf_obs.items()})
