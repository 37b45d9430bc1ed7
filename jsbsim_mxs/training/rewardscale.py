"""Training rewards scaled per demanded manoeuvre (`train.reward_scale`), for one network that
flies several manoeuvres (runs F, G).

One value network fits every manoeuvre's returns. A descent ends with -1000 when it breaks a
limit and 5..130 when it does not; a hover earns 0..5 until it first hovers, then up to 110.
Whichever is larger sets the scale the value network fits, and the other's advantages become
noise. Each manoeuvre is its own episode and the observation's one-hot says which, so scaling a
manoeuvre's rewards by a positive factor leaves its best flight unchanged; only the training
signal changes. Two forms:

- a list of factors, one per manoeuvre in the order of `env.manoeuvres` (e.g. `[1.0, 0.01]`);
- `"per_manoeuvre"`: each manoeuvre's rewards divided by the spread (standard deviation) of its
  episode returns so far in training, never by less than 1, so the scales follow the agent as
  it learns (the descent's spread falls as it stops crashing, the hover's grows as it hovers).
  The statistics are part of every checkpoint, so a resumed run carries on with them.

The wrappers sit outside the SB3 Monitor: the monitor, the evaluations and every table keep the
true rewards.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym

PER_MANOEUVRE = "per_manoeuvre"
MIN_SPREAD = 1.0  # rewards are only ever scaled down, never up


class ScaledReward(gym.Wrapper):
    """Rewards multiplied by a fixed factor per demanded manoeuvre."""

    def __init__(self, env: gym.Env, scale: tuple[float, ...]) -> None:
        super().__init__(env)
        self.factors = dict(zip(env.unwrapped.manoeuvre_names, scale, strict=True))

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward * self.factors[info["manoeuvre"]], terminated, truncated, info


class ReturnSpreadScaledReward(gym.Wrapper):
    """Rewards divided by the standard deviation of the manoeuvre's past episode returns.

    `norm_state` holds everything to carry over (JSON-able): per manoeuvre the count, mean and
    sum of squared deviations of its finished episodes' true returns (Welford's update)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.norm_state: dict[str, list[float]] = {
            m: [0, 0.0, 0.0] for m in env.unwrapped.manoeuvre_names}
        self._episode_return = 0.0

    def spread(self, manoeuvre: str) -> float:
        """The divisor of this manoeuvre's rewards now."""
        n, _, m2 = self.norm_state[manoeuvre]
        return max(math.sqrt(m2 / n), MIN_SPREAD) if n >= 2 else MIN_SPREAD

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._episode_return = 0.0
        return self.env.reset(**kwargs)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        m = info["manoeuvre"]
        scaled = reward / self.spread(m)  # by the spread before this episode counts
        self._episode_return += float(reward)
        if terminated or truncated:
            n, mean, m2 = self.norm_state[m]
            n += 1
            delta = self._episode_return - mean
            mean += delta / n
            self.norm_state[m] = [n, mean, m2 + delta * (self._episode_return - mean)]
        return obs, scaled, terminated, truncated, info


def scale_rewards(env: gym.Env, scale: tuple[float, ...] | str) -> gym.Env:
    """`env` in the wrapper `train.reward_scale` asks for (a list of factors or
    "per_manoeuvre")."""
    if scale == PER_MANOEUVRE:
        return ReturnSpreadScaledReward(env)
    return ScaledReward(env, tuple(scale))


def norm_states(venv: Any) -> list[dict[str, list[float]]] | None:
    """Each training env's return statistics, or None when the envs do not keep any."""
    if not all(venv.env_is_wrapped(ReturnSpreadScaledReward)):
        return None
    # Copies: a snapshot taken at a rollout's start is saved after the rollout.
    return [{m: list(v) for m, v in s.items()} for s in venv.get_attr("norm_state")]


def restore_norm_states(venv: Any, states: list[dict[str, list[float]]]) -> list[str]:
    """Put saved return statistics back; returns notes on what could not be."""
    if not all(venv.env_is_wrapped(ReturnSpreadScaledReward)):
        return ["the checkpoint has reward-scale statistics but this run does not use them"]
    if len(states) != venv.num_envs:
        return [f"the checkpoint has reward-scale statistics for {len(states)} env(s), not "
                f"{venv.num_envs}; the envs start afresh"]
    for i, s in enumerate(states):
        venv.set_attr("norm_state", {m: list(v) for m, v in s.items()}, indices=[i])
    return []
