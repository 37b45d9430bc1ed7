"""The run config's schema: every table and key with its default and its check.

Run configurations are one declarative TOML file per training run (in the style of rl-zoo3).

A file has a top-level ``description`` and the tables ``[env]`` (keyword arguments of the
Gymnasium environment), ``[policy]`` (network shape), the trainer's table and ``[train]``, and
optionally ``[normalize]``. Every key is optional except ``env.manoeuvre`` or ``env.manoeuvres``;
unknown keys are errors, so a typo never silently falls back to a default. The seven published
runs ship as presets A-G.

The trainer is ``train.algo``: ``"PPO"`` (the default, the published one), ``"SAC"`` or ``"TD3"``
(SB3's). Its keyword arguments go in the table named after it, ``[ppo]``, ``[sac]`` or ``[td3]``
(only the chosen one may be given). ``[ppo]`` always holds the ten published keys, range-checked;
any other keyword of the algorithm's constructor (``target_kl``, ``use_sde``, ``buffer_size``,
``learning_starts``, ...) may be added and is checked against SB3's own signature: an unknown key
or a value of the wrong type is an error listing the valid keys. ``[sac]`` and ``[td3]`` are
written out with every SB3 default resolved. ``action_noise`` of SAC/TD3 is a number: the sigma of
Gaussian noise on the [-1, 1] action. ``[policy]`` has ``depth``, ``width`` and ``activation`` (the
``net_arch`` and ``activation_fn``) and takes any other keyword of the algorithm's policy class
(``log_std_init``, ``ortho_init``, ...), checked the same way. Keywords that name Python objects
(classes, schedules) and the ones the trainer sets itself (env, seed, device, ...) are refused;
``train.lr_schedule = "linear"`` makes the trainer's learning rate fall linearly to 0 over the run.
``train.advantage_norm = "per_manoeuvre"`` (PPO, several manoeuvres) normalises each rollout's
advantages within each demanded manoeuvre instead of SB3's per minibatch, so one manoeuvre's
large rewards (a descent's -1000) do not drown another's small ones (a hover's 0..100).
``train.reward_scale = [1.0, 0.01]`` multiplies the training rewards of each manoeuvre of
``env.manoeuvres`` (in that order), so one value network fits both on a like scale; with
``"per_manoeuvre"`` each manoeuvre's rewards are divided by the spread of its episode returns so
far (``jsbsim_mxs.training.rewardscale``). Each manoeuvre's best flight is unchanged by it, and
evaluations, logs and the monitor keep the true rewards. ``policy.critic = "per_manoeuvre"`` (PPO,
several manoeuvres) gives each manoeuvre a value network of its own, ``policy.actor =
"per_manoeuvre"`` an output layer of its own behind the shared hidden layers
(``jsbsim_mxs.training.critics``).

``[normalize]`` switches SB3's ``VecNormalize`` on: ``obs`` and/or ``reward`` (both off by default;
the table is written only when one is on), ``clip_obs``, ``clip_reward``, ``epsilon``. The
statistics are saved with the model and used, frozen, wherever the policy flies.

A manoeuvre is named as the environment takes it: a registered name, ``"package.module:Class"``
or ``"path/to/file.py:Class"`` (a relative path is relative to the config file). Its parameters
are keys of ``[env]`` beside the environment's own, checked against the parameters the manoeuvre
declares (``jsbsim_mxs.manoeuvres``); with several manoeuvres a key goes to each that takes it.
A loaded config names each manoeuvre so that a fresh process finds it again (the registered name
of a published manoeuvre, else the import path or absolute file path), so a run folder's
``config.toml`` is enough to evaluate it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, NamedTuple

from ..envs.options import OPTIONS
from ..envs.rewards import _PUBLISHED
from ..flight.demonstrators import DEMONSTRATORS
from ..manoeuvres import (
    Param,
    manoeuvre_class,
    manoeuvre_params,
)
from .algorithms import ALGORITHMS

PUBLISHED_AIRSPEEDS = (15.0, 17.5, 20.0, 22.5, 25.0)  # m/s, the paper's trim points
# The published manoeuvres' parameters (v0 is not settable: it stays the published 15 m/s). A
# config always holds a value for each, the default when unused, as it did before manoeuvres
# could come from outside the package; other manoeuvres' parameters are held only when used.
_PUBLISHED_PARAMS: dict[str, Param] = {}
for _cls in _PUBLISHED:
    for _key, _p in manoeuvre_params(_cls, settable_only=True).items():
        _PUBLISHED_PARAMS.setdefault(_key, _p)
MANOEUVRE_KEYS = tuple(_PUBLISHED_PARAMS)


class ConfigError(ValueError):
    """A config that cannot be used; the message names the file and the dotted key."""


class _Rule(NamedTuple):
    """A key's rule: ``test`` accepts a value, ``convert`` normalises it, ``what`` explains it."""

    what: str
    test: Callable[[Any], bool]
    convert: Callable[[Any], Any] = lambda v: v


def _is_num(v: Any) -> bool:  # bool is an int subclass: True must not pass as 1
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _seq(v: Any) -> bool:
    return isinstance(v, (list, tuple))


def _num(what: str = "a finite number", ok: Callable[[float], bool] = lambda v: True) -> _Rule:
    return _Rule(what, lambda v: _is_num(v) and ok(v), float)


def _int(lo: int, hi: int | None = None) -> _Rule:
    what = f"an integer >= {lo}" if hi is None else f"an integer in {lo}..{hi:_}"
    return _Rule(
        what,
        lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= lo
        and (hi is None or v <= hi),
    )


def _choice(*options: str) -> _Rule:
    return _Rule("one of " + ", ".join(map(repr, options)), lambda v: v in options)


_WAYPOINTS = _Rule(
    "a list of [x, z] pairs of numbers (metres, z down)",
    lambda v: _seq(v) and all(_seq(p) and len(p) == 2 and all(map(_is_num, p)) for p in v),
    lambda v: tuple((float(x), float(z)) for x, z in v),
)

#: Years of training at thousands of steps/s: a total beyond it is a typo (--steps 1e20).
MAX_TIMESTEPS = 10**12
_BOOL = _Rule("true or false", lambda v: isinstance(v, bool))
# Keys written out (and passed to the env) only when set: published configs stay as they were.
_OPTIONAL_ENV = {o.name: o.default for o in OPTIONS if o.optional}
_POSITIVE = _num("a number > 0", lambda v: v > 0)
_NON_NEGATIVE = _num("a number >= 0", lambda v: v >= 0)

# table -> key -> (default, checker); the order here is the order to_toml writes.
_SCHEMA: dict[str, dict[str, tuple[Any, _Rule]]] = {
    # Declared once, with the env's other options, in jsbsim_mxs.envs.options.
    "env": {o.name: (o.default, _Rule(o.what, o.test, lambda v, o=o: o.check(v, f"env.{o.name}")))
            for o in OPTIONS if o.config},
    "policy": {
        "depth": (2, _int(1)),
        "width": (64, _int(1)),
        "activation": ("tanh", _choice("tanh", "relu")),
        # "per_manoeuvre": one value network / actor output layer per demanded manoeuvre (PPO,
        # several manoeuvres; jsbsim_mxs.training.critics); written only when set
        "critic": ("shared", _choice("shared", "per_manoeuvre")),
        "actor": ("shared", _choice("shared", "per_manoeuvre")),
    },
    "ppo": {  # SB3 2.x defaults
        "learning_rate": (3e-4, _POSITIVE),
        "n_steps": (2048, _int(2)),  # SB3 needs n_steps * n_envs > 1
        "batch_size": (64, _int(2)),  # SB3 rejects 1 (advantage normalisation)
        "n_epochs": (10, _int(1)),
        "gamma": (0.99, _num("a number in (0, 1]", lambda v: 0 < v <= 1)),
        "gae_lambda": (0.95, _num("a number in [0, 1]", lambda v: 0 <= v <= 1)),
        "clip_range": (0.2, _POSITIVE),
        "ent_coef": (0.0, _NON_NEGATIVE),
        "vf_coef": (0.5, _NON_NEGATIVE),
        "max_grad_norm": (0.5, _POSITIVE),
    },
    "sac": {},  # SAC's keywords: SB3's signature (jsbsim_mxs.training.algorithms)
    "td3": {},
    "train": {
        "algo": ("PPO", _choice(*ALGORITHMS)),  # written only when not PPO
        # "linear": the learning rate falls from the trainer's learning_rate to 0 over the run
        # (rl-zoo3's lin_ schedules); written only when not "constant"
        "lr_schedule": ("constant", _choice("constant", "linear")),
        # "per_manoeuvre": advantages normalised within each demanded manoeuvre of a rollout
        # (PPO, several manoeuvres; jsbsim_mxs.training.algorithms); written only when set
        "advantage_norm": ("minibatch", _choice("minibatch", "per_manoeuvre")),
        # Training rewards multiplied per demanded manoeuvre (one factor each, in the order of
        # env.manoeuvres); evaluations and logs keep the true rewards; written only when set
        # (or "per_manoeuvre": divided by the spread of its episode returns so far;
        # jsbsim_mxs.training.rewardscale)
        "reward_scale": ((), _Rule(
            "'per_manoeuvre' or a list of numbers > 0, one per manoeuvre",
            lambda v: v == "per_manoeuvre" or (
                _seq(v) and all(_is_num(x) and x > 0 for x in v)),
            lambda v: v if isinstance(v, str) else tuple(float(x) for x in v))),
        # "per_network": PPO's gradient clipped to ppo.max_grad_norm in the actor and the critic
        # separately, not over both at once (jsbsim_mxs.training.algorithms.clip_per_network);
        # written only when set
        "grad_clip": ("global", _choice("global", "per_network")),
        "timesteps": (500_000, _int(1, MAX_TIMESTEPS)),
        "seed": (0, _int(0, 2**32 - 1)),  # numpy seeds are 0..2**32-1
        "n_envs": (1, _int(1)),
        "vec_env": ("dummy", _choice("dummy", "subproc")),
        "checkpoint_every": (50_000, _int(1)),
        "eval_episodes": (1, _int(0)),  # episodes of the evaluation after training; 0 skips it
        "eval_every": (20_000, _int(0)),  # steps between evaluations during training; 0: none
        "eval_during_episodes": (3, _int(1)),  # episodes per manoeuvre of each of those
        # Stop at the first of those evaluations that passes the success test (every episode
        # of every manoeuvre): a time-to-success measurement; written only when true
        "until_success": (False, _BOOL),
        # The same float operations on every x86 CPU (ATen default kernels, MKL COMPATIBLE;
        # jsbsim_mxs.training.kernels); false: the machine's fastest. Written only when false
        "reproducible": (True, _BOOL),
        # Start from another run's weights (a curriculum or fine-tune;
        # jsbsim_mxs.training.warmstart): a run folder or a model file in one; written only when set
        "init_from": ("", _Rule("a trained run folder or a model file in one, '' for none",
                                lambda v: isinstance(v, str), str)),
        # Pretrain PPO's policy by imitating a demonstrator, DAgger, before training
        # (jsbsim_mxs.training.imitate): its name, '' for none; the three written only when set
        "imitate": ("", _choice("", *DEMONSTRATORS)),
        "imitate_episodes": (60, _int(1)),  # episodes flown per round
        "imitate_rounds": (4, _int(0)),  # DAgger rounds after the demonstrator's own
        # Weight of the imitation loss on the DAgger data kept in every PPO update after it
        # (a demonstration-augmented policy gradient); 0: PPO alone
        "imitate_keep": (0.0, _NON_NEGATIVE),
        # "linear": that weight falls from imitate_keep to 0 over the run, as PPO's progress
        # (the learning rate's lin_ schedule), so PPO may leave the demonstrator late in training
        "imitate_keep_schedule": ("constant", _choice("constant", "linear")),
    },
    "normalize": {  # SB3 VecNormalize; written only when obs or reward is on
        "obs": (False, _BOOL),
        "reward": (False, _BOOL),
        "clip_obs": (10.0, _POSITIVE),
        "clip_reward": (10.0, _POSITIVE),
        "epsilon": (1e-8, _POSITIVE),
    },
}
# [train] keys a config file holds only when they differ from their defaults (the imitation's
# counts also whenever `imitate` is set), so a published run's file is as it always was.
TRAIN_WRITTEN_WHEN_SET = ("algo", "lr_schedule", "advantage_norm", "reward_scale", "reproducible",
                          "init_from", "until_success", "grad_clip", "imitate",
                          "imitate_episodes", "imitate_rounds", "imitate_keep",
                          "imitate_keep_schedule")
# The trainer's table of each algorithm; keys beyond _SCHEMA's are checked against SB3.
ALGO_TABLES = {"PPO": "ppo", "SAC": "sac", "TD3": "td3"}
_DESCRIPTION = _Rule("a string", lambda v: isinstance(v, str))
# Tables whose keys go beyond the schema: manoeuvre parameters, SB3 keywords.
_OPEN_TABLES = ("env", "policy", *ALGO_TABLES.values())


def _defaults(table: str) -> dict[str, Any]:
    out = {key: default for key, (default, _) in _SCHEMA[table].items()}
    if table == "env":
        out.update({key: p.default for key, p in _PUBLISHED_PARAMS.items()})
    return out


def _specs(env: Mapping[str, Any]) -> tuple[Any, ...]:
    return env["manoeuvres"] or (env["manoeuvre"],)


def _takes(specs: tuple[Any, ...], base: Path | None = None) -> dict[str, dict[str, Param]]:
    """Manoeuvre name -> the parameters it takes, for the chosen manoeuvre(s)."""
    out = {}
    for spec in specs:
        cls = manoeuvre_class(spec, base=base)
        out[cls.name] = manoeuvre_params(cls, settable_only=True)
    return out


def _used(takes: Mapping[str, Mapping[str, Param]]) -> tuple[str, ...]:
    """The parameters the chosen manoeuvre(s) take (the union): published ones first, in their
    order, then the others in the order the manoeuvres declare them."""
    keys = [k for k in MANOEUVRE_KEYS if any(k in t for t in takes.values())]
    for t in takes.values():
        keys += [k for k in t if k not in keys]
    return tuple(keys)


def _env_items(env: Mapping[str, Any]) -> Iterator[tuple[str, Any]]:
    """The env settings that mean something for this manoeuvre choice, in schema order."""
    used = _used(_takes(_specs(env)))
    for key in _SCHEMA["env"]:
        if key == "manoeuvre" and env["manoeuvre"] is None:
            continue
        if key == "manoeuvres" and not env["manoeuvres"]:
            continue
        if key in _OPTIONAL_ENV and env[key] == _OPTIONAL_ENV[key]:
            continue
        yield key, env[key]
        if key == "reduced_observation":
            yield from ((k, env[k]) for k in used)
