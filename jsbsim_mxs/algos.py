"""The SB3 algorithms a run may train with, and their keyword arguments checked against SB3.

A run config names the algorithm (``train.algo``: PPO, the published, or SAC, TD3) and gives its
keyword arguments in the table of that name (``[ppo]``, ``[sac]``, ``[td3]``) and the policy's in
``[policy]``. Any keyword the SB3 constructor takes may be given; a name it does not take is an
error (with the nearest valid names), so a typo never silently falls back to a default. The
signatures are read with :func:`inspect.signature` from the installed SB3, so the valid names
follow the installed version. Arguments that take Python objects (classes, schedules, noise
objects) cannot be written in TOML and are refused; so are those the trainer sets itself.
"""

from __future__ import annotations

import difflib
import inspect
import math
from functools import cache
from typing import Any

ALGOS = ("PPO", "SAC", "TD3")
TABLES = {"PPO": "ppo", "SAC": "sac", "TD3": "td3"}
# Set by the trainer: where and how it trains, never by a config.
_OWNED_ALGO = frozenset({"self", "policy", "env", "seed", "verbose", "device", "tensorboard_log",
                         "policy_kwargs", "_init_setup_model"})
_OWNED_POLICY = frozenset({"self", "observation_space", "action_space", "lr_schedule",
                           "net_arch", "activation_fn"})
# Take Python objects: not expressible in a TOML config.
_OBJECTS = frozenset({"rollout_buffer_class", "rollout_buffer_kwargs", "replay_buffer_class",
                      "replay_buffer_kwargs", "action_noise", "features_extractor_class",
                      "features_extractor_kwargs", "optimizer_class", "optimizer_kwargs"})


class KwargsError(ValueError):
    """A keyword argument SB3 would not take; the message names the key."""


def algo_class(name: str) -> type:
    import stable_baselines3

    return getattr(stable_baselines3, name)


@cache
def algo_parameters(name: str) -> dict[str, inspect.Parameter]:
    """The keywords of ``name``'s constructor a config may set."""
    params = inspect.signature(algo_class(name).__init__).parameters
    return {k: p for k, p in params.items() if k not in _OWNED_ALGO | _OBJECTS}


@cache
def policy_parameters(name: str) -> dict[str, inspect.Parameter]:
    """The keywords of ``name``'s MlpPolicy a config may set (beyond depth, width, activation)."""
    policy = algo_class(name).policy_aliases["MlpPolicy"]
    params = inspect.signature(policy.__init__).parameters
    return {k: p for k, p in params.items() if k not in _OWNED_POLICY | _OBJECTS}


def _fits(value: Any, default: Any) -> bool:
    """A loose type check from the default's type; SB3 checks the rest when it is built."""
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, (int, float)):
        return (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(value))
    if isinstance(default, str):
        return isinstance(value, (str, int, float)) and not isinstance(value, bool)
    return True  # None or a union default: anything TOML holds, SB3 decides


def check_kwargs(kwargs: dict[str, Any], params: dict[str, inspect.Parameter], where: str,
                 owner: str) -> None:
    """Raise KwargsError unless every key of ``kwargs`` is one of ``params`` with a value of the
    default's type; ``where`` is the table (e.g. "sac"), ``owner`` what takes it (e.g. "SAC")."""
    for key, value in kwargs.items():
        if key not in params:
            near = difflib.get_close_matches(key, params, n=3)
            hint = f"; did you mean {' or '.join(near)}?" if near else \
                f"; valid: {', '.join(sorted(params))}"
            raise KwargsError(f"unknown key {where}.{key}: {owner} takes no such argument{hint}")
        default = params[key].default
        if default is not inspect.Parameter.empty and not _fits(value, default):
            raise KwargsError(f"{where}.{key} must be like its SB3 default {default!r} "
                              f"({type(default).__name__}), got {value!r}")
