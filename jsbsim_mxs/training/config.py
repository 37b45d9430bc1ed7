"""Run configurations: one declarative TOML file per training run (in the style of rl-zoo3).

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

import csv
import io
import json
import math
import os
import tomllib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from jsbsim_mxs.envs.options import AIRSPEED_RANGE, OPTIONS
from jsbsim_mxs.envs.rewards import _PUBLISHED
from jsbsim_mxs.manoeuvres import (
    Manoeuvre,
    ManoeuvreError,
    Param,
    manoeuvre_class,
    manoeuvre_params,
    manoeuvre_spec,
)
from jsbsim_mxs.training.algorithms import ALGORITHMS, KeywordError

PUBLISHED_PRESETS = ("A", "B", "C", "D", "E", "F", "G")
# Every TOML file in presets/ is a preset: the published runs and our own (e.g. A-wind).
# The presets are the data package jsbsim_mxs/presets/, beside this stage's folder.
PRESET_DIR = Path(__file__).resolve().parent.parent / "presets"
PRESETS = tuple(sorted(p.stem for p in PRESET_DIR.glob("*.toml")))
# Published run -> (the preset that learns it in most seeds, the model file that is its
# controller: model.zip, or best_model.zip for the best evaluation during training);
# docs/RESULTS.md, "Recipes".
RECIPES = {"A": ("A-recipe", "best_model.zip"), "B": ("B-recipe", "best_model.zip"),
           "C": ("C-recipe", "best_model.zip"), "D": ("D-recipe", "model.zip"),
           "E": ("E-wind", "model.zip"), "F": ("F-recipe", "best_model.zip"),
           "G": ("G-recipe", "best_model.zip")}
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
        "timesteps": (500_000, _int(1, MAX_TIMESTEPS)),
        "seed": (0, _int(0, 2**32 - 1)),  # numpy seeds are 0..2**32-1
        "n_envs": (1, _int(1)),
        "vec_env": ("dummy", _choice("dummy", "subproc")),
        "checkpoint_every": (50_000, _int(1)),
        "eval_episodes": (1, _int(0)),  # episodes of the evaluation after training; 0 skips it
        "eval_every": (20_000, _int(0)),  # steps between evaluations during training; 0: none
        "eval_during_episodes": (3, _int(1)),  # episodes per manoeuvre of each of those
        # The same float operations on every x86 CPU (ATen default kernels, MKL COMPATIBLE;
        # jsbsim_mxs.training.kernels); false: the machine's fastest. Written only when false
        "reproducible": (True, _BOOL),
    },
    "normalize": {  # SB3 VecNormalize; written only when obs or reward is on
        "obs": (False, _BOOL),
        "reward": (False, _BOOL),
        "clip_obs": (10.0, _POSITIVE),
        "clip_reward": (10.0, _POSITIVE),
        "epsilon": (1e-8, _POSITIVE),
    },
}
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


@dataclass(frozen=True)
class RunConfig:
    """A validated run; every setting resolved. ``source`` is not part of equality."""

    description: str
    env: dict[str, Any]
    policy: dict[str, Any]
    ppo: dict[str, Any]
    train: dict[str, Any]
    sac: dict[str, Any] = field(default_factory=dict)  # held only when train.algo chooses it
    td3: dict[str, Any] = field(default_factory=dict)
    normalize: dict[str, Any] = field(default_factory=lambda: _defaults("normalize"))
    source: str = field(default="<memory>", compare=False)

    @property
    def algo(self) -> str:
        """The trainer: "PPO", "SAC" or "TD3"."""
        return self.train["algo"]

    @property
    def algo_table(self) -> dict[str, Any]:
        """The chosen trainer's keyword arguments (``self.ppo`` for PPO)."""
        return getattr(self, ALGO_TABLES[self.algo])

    @property
    def normalized(self) -> bool:
        """Whether training wraps the envs in a VecNormalize."""
        return bool(self.normalize["obs"] or self.normalize["reward"])

    @property
    def per_manoeuvre_advantages(self) -> bool:
        """Whether PPO's advantages are normalised within each demanded manoeuvre."""
        return self.train["advantage_norm"] == "per_manoeuvre"

    def env_kwargs(self) -> dict[str, Any]:
        """Keyword arguments for ``gymnasium.make(self.env_id(), **kwargs)``."""
        return {k: v for k, v in _env_items(self.env) if k != "six_dof"}

    def env_id(self) -> str:
        """The registered environment this run flies: MXS-v0, or MXS6-v0 with ``six_dof``."""
        return "jsbsim_mxs/MXS6-v0" if self.env["six_dof"] else "jsbsim_mxs/MXS-v0"

    def env_class(self) -> type:
        """MXSEnv, or MXS6Env with ``six_dof``; build it from ``env_kwargs()`` or a variant."""
        if self.env["six_dof"]:
            from ..envs.env6 import MXS6Env

            return MXS6Env
        from ..envs.env import MXSEnv

        return MXSEnv

    def make_env(self, **overrides: Any) -> Any:
        """The run's environment, unwrapped (no TimeLimit: ``max_steps`` ends episodes)."""
        return self.env_class()(**{**self.env_kwargs(), **overrides})

    def algo_kwargs(self) -> dict[str, Any]:
        """The trainer's constructor keywords; env, seed, device and verbose are left out, and
        the policy unless it is not "MlpPolicy" (``algorithms.build_model`` adds them)."""
        import torch  # heavy: only the trainer needs it

        activation = {"tanh": torch.nn.Tanh, "relu": torch.nn.ReLU}[self.policy["activation"]]
        layers = [self.policy["width"]] * self.policy["depth"]
        critic = "vf" if self.algo == "PPO" else "qf"
        net_arch = {"pi": list(layers), critic: list(layers)}
        extra = {k: v for k, v in self.policy.items() if k not in _SCHEMA["policy"]}
        table = dict(self.algo_table)
        if self.train["lr_schedule"] == "linear":
            from .algorithms import LinearSchedule

            table["learning_rate"] = LinearSchedule(float(table["learning_rate"]))
        if self.per_manoeuvre_advantages:  # the trainer normalises them, per manoeuvre
            table["normalize_advantage"] = False
        policy_kwargs = {"net_arch": net_arch, "activation_fn": activation, **extra}
        if "per_manoeuvre" in (self.policy["critic"], self.policy["actor"]):
            from .critics import PerManoeuvrePolicy

            table["policy"] = PerManoeuvrePolicy
            policy_kwargs.update(n_manoeuvres=len(self.env["manoeuvres"]),
                                 critic=self.policy["critic"], actor=self.policy["actor"])
        return {**table, "policy_kwargs": policy_kwargs}

    def ppo_kwargs(self) -> dict[str, Any]:
        """PPO constructor keywords (a PPO run's ``algo_kwargs``)."""
        if self.algo != "PPO":
            raise ConfigError(f"{self.source}: train.algo is {self.algo}, not PPO")
        return self.algo_kwargs()

    def to_toml(self) -> str:
        """Every setting written out, in a fixed order; load_config reads it back unchanged.
        Only the chosen trainer's table is written, ``train.algo`` only when it is not PPO and
        ``[normalize]`` only when it is on, so a published run's file is as it always was."""
        lines = [f"description = {_toml(self.description)}"]
        for table in _SCHEMA:
            values = getattr(self, table)
            if table in ALGO_TABLES.values() and table != ALGO_TABLES[self.algo]:
                continue
            if table == "normalize" and not self.normalized:
                continue
            if table == "env":
                items: Any = _env_items(values)
            elif table == "train":
                items = [(k, v) for k, v in values.items()
                         if (k, v) not in (("algo", "PPO"), ("lr_schedule", "constant"),
                                           ("advantage_norm", "minibatch"),
                                           ("reward_scale", ()), ("reproducible", True))]
            else:
                items = values.items()
            if table == "ppo":  # the published keys, then any others in name order
                items = [*((k, values[k]) for k in _SCHEMA["ppo"]),
                         *sorted((k, v) for k, v in values.items() if k not in _SCHEMA["ppo"])]
            if table == "policy":
                items = [*((k, values[k]) for k in _SCHEMA["policy"]
                           if k not in ("critic", "actor") or values[k] != "shared"),
                         *sorted((k, v) for k, v in values.items()
                                 if k not in _SCHEMA["policy"])]
            lines += ["", f"[{table}]", *(f"{key} = {_toml(value)}" for key, value in items)]
        return "\n".join(lines) + "\n"

    def with_overrides(
        self, mapping: Mapping[str, object], source: str = "<overrides>"
    ) -> RunConfig:
        """A copy with dotted keys ("train.seed", "env.x_lim") replaced, validated like a file.

        Parameters inherited from this config that a newly chosen manoeuvre does not take are
        dropped (back to defaults); only keys named in ``mapping`` must fit the manoeuvre.
        """
        raw: dict[str, Any] = {}
        for key, value in mapping.items():
            table, dot, name = str(key).partition(".")
            if not dot:
                if key in _SCHEMA:
                    raise ConfigError(f"{source}: {key} is a table; set its keys as {key}.KEY")
                raw[key] = value
            elif not isinstance(raw.setdefault(table, {}), dict):
                raise ConfigError(f"{source}: {table} is not a table (in {key})")
            else:
                raw[table][name] = value
        return _resolve(raw, source, self, f"{self.source} + {source}")


def _toml(v: Any) -> str:
    """The TOML form of the few value types a config holds."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return f"{v:_}" if abs(v) >= 10_000 else str(v)  # 1_500_000 reads better
    if isinstance(v, float):
        return repr(v)  # shortest round-tripping form, always with "." or "e"
    if isinstance(v, str):
        esc = {'"': '\\"', "\\": "\\\\"}
        chars = (
            esc.get(c) or (f"\\u{ord(c):04x}" if ord(c) < 0x20 or ord(c) == 0x7F else c) for c in v
        )
        return '"' + "".join(chars) + '"'
    if _seq(v):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    if isinstance(v, Mapping):  # inline table
        return "{" + ", ".join(f"{k} = {_toml(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"cannot write {v!r} as TOML")


def _resolve(raw: Mapping[str, Any], where: str, base: RunConfig | None, source: str,
             folder: Path | None = None) -> RunConfig:
    """Validate ``raw`` (the explicitly set keys) on top of ``base`` or the defaults; relative
    manoeuvre file paths are relative to ``folder`` (else the working folder)."""

    def fail(message: str) -> None:
        raise ConfigError(f"{where}: {message}")

    def check(key: str, rule: _Rule, value: Any) -> Any:
        if not rule.test(value):
            fail(f"{key} must be {rule.what}, got {value!r}")
        try:
            return rule.convert(value)
        except ValueError as exc:  # a wind spec's own, precise message
            fail(str(exc))

    for key, value in raw.items():
        if key != "description" and key not in _SCHEMA:
            kind = "table" if isinstance(value, dict) else "key"
            fail(f"unknown {kind} {key}; valid: description, [{'], ['.join(_SCHEMA)}]")
    tables: dict[str, dict[str, Any]] = {}
    for table, schema in _SCHEMA.items():
        given = raw.get(table, {})
        if not isinstance(given, dict):
            fail(f"{table} must be a table, got {given!r}")
        for key in given:  # [env] also holds manoeuvre parameters, these SB3 keywords
            if key not in schema and table not in _OPEN_TABLES:
                fail(f"unknown key {table}.{key}; valid keys: {', '.join(schema)}")
        tables[table] = dict(getattr(base, table)) if base else _defaults(table)
        tables[table].update({k: check(f"{table}.{k}", schema[k][1], v) for k, v in given.items()
                              if k in schema})
    description = base.description if base else ""
    if "description" in raw:
        description = check("description", _DESCRIPTION, raw["description"])
    _resolve_trainer(tables, raw, base, fail)

    env, explicit = tables["env"], set(raw.get("env", {}))
    if base:  # an override choosing manoeuvre(s) replaces the other form from the base config
        if "manoeuvre" in explicit and "manoeuvres" not in explicit:
            env["manoeuvres"] = ()
        if env["manoeuvres"] and "manoeuvres" in explicit and "manoeuvre" not in explicit:
            env["manoeuvre"] = None
    if env["manoeuvre"] is not None and env["manoeuvres"]:
        fail("env.manoeuvre and env.manoeuvres are both set; give exactly one")
    if env["manoeuvre"] is None and not env["manoeuvres"]:
        fail("env.manoeuvre (or a non-empty env.manoeuvres) is required")
    _resolve_manoeuvres(env, raw.get("env", {}), base, fail, folder)
    if tables["train"]["advantage_norm"] == "per_manoeuvre":
        _check_per_manoeuvre(tables, fail, "train.advantage_norm = 'per_manoeuvre'")
        if "normalize_advantage" in tables["ppo"]:
            fail("train.advantage_norm = 'per_manoeuvre' replaces ppo.normalize_advantage; "
                 "give one of them")
    for key in ("critic", "actor"):
        if tables["policy"][key] == "per_manoeuvre":
            _check_per_manoeuvre(tables, fail, f"policy.{key} = 'per_manoeuvre'")
    scale = tables["train"]["reward_scale"]
    if scale and not env["manoeuvres"]:
        fail("train.reward_scale is for several manoeuvres (env.manoeuvres); this run flies one")
    if scale and not isinstance(scale, str) and len(scale) != len(env["manoeuvres"]):
        fail(f"train.reward_scale needs one factor per manoeuvre of env.manoeuvres "
             f"({len(env['manoeuvres'])}), got {len(scale)}")
    # Caught here rather than at the first env reset, minutes into a run.
    speed, noise = env["airspeed"], env["airspeed_noise"]
    if env["start"] == "published" and speed not in PUBLISHED_AIRSPEEDS:
        fail(
            f"env.airspeed must be one of {', '.join(f'{s:g}' for s in PUBLISHED_AIRSPEEDS)} "
            f"with env.start = 'published' (or use start = 'trim'), got {speed!r}"
        )
    if not AIRSPEED_RANGE[0] <= speed - noise <= speed + noise <= AIRSPEED_RANGE[1]:
        fail(f"env.airspeed_noise must keep airspeed within 10..25 m/s, got {speed:g} ± {noise:g}")
    return RunConfig(description, source=source, **tables)


def _check_per_manoeuvre(tables: dict[str, dict[str, Any]], fail: Callable[[str], Any],
                         what: str) -> None:
    """A setting ``what`` that works per demanded manoeuvre (advantages, networks) reads it from
    the one-hot of PPO's rollout: PPO and several manoeuvres only."""
    if tables["train"]["algo"] != "PPO":
        fail(f"{what} is for PPO; train.algo is {tables['train']['algo']!r}")
    if len(tables["env"]["manoeuvres"]) < 2:
        fail(f"{what} needs several manoeuvres (env.manoeuvres); this run flies one")


def _count(lo: int) -> Callable[[Any], bool]:
    return lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= lo


def _train_freq(v: Any) -> bool:  # SB3: an int, or (n, "step" | "episode")
    if _seq(v):
        return len(v) == 2 and _count(1)(v[0]) and v[1] in ("step", "episode")
    return _count(1)(v)


#: Ranges of the trainers' SB3 keywords, whichever algorithm takes them: SB3 checks their types
#: only, and a value out of range fails deep inside torch or trains nothing.
_TRAINER_RANGES: dict[str, tuple[str, Callable[[Any], bool]]] = {
    "learning_rate": ("a number in (0, 1]", lambda v: _is_num(v) and 0 < v <= 1),
    "gamma": ("a number in (0, 1]", lambda v: _is_num(v) and 0 < v <= 1),
    "gae_lambda": ("a number in [0, 1]", lambda v: _is_num(v) and 0 <= v <= 1),
    "tau": ("a number in (0, 1] (the soft-update fraction)", lambda v: _is_num(v) and 0 < v <= 1),
    "target_kl": ("a number > 0", lambda v: _is_num(v) and v > 0),
    "clip_range_vf": ("a number > 0", lambda v: _is_num(v) and v > 0),
    "batch_size": ("an integer >= 1", _count(1)),
    "buffer_size": ("an integer >= 1", _count(1)),
    "learning_starts": ("an integer >= 0", _count(0)),
    "train_freq": ("an integer >= 1, or [n >= 1, 'step' or 'episode']", _train_freq),
    "gradient_steps": ("an integer >= 1, or -1 (as many as env steps)",
                       lambda v: v == -1 or _count(1)(v)),
    "target_update_interval": ("an integer >= 1", _count(1)),
    "policy_delay": ("an integer >= 1", _count(1)),
    "n_epochs": ("an integer >= 1", _count(1)),
    "target_policy_noise": ("a number >= 0", lambda v: _is_num(v) and v >= 0),
    "target_noise_clip": ("a number >= 0", lambda v: _is_num(v) and v >= 0),
    "ent_coef": ("a number >= 0, 'auto' or 'auto_X' with X > 0",
                 lambda v: (_is_num(v) and v >= 0) or v == "auto" or (
                     isinstance(v, str) and v.startswith("auto_")
                     and _is_num(_float_or_none(v[5:])) and float(v[5:]) > 0)),
}


def _float_or_none(text: str) -> float | None:
    try:
        return float(text)
    except ValueError:
        return None


def _check_trainer_ranges(tables: dict[str, dict[str, Any]], fail: Callable[[str], Any]) -> None:
    algo = tables["train"]["algo"]
    own = ALGO_TABLES[algo]
    for key, value in tables[own].items():
        if key in _TRAINER_RANGES and value is not None:
            what, ok = _TRAINER_RANGES[key]
            if not ok(value):
                fail(f"{own}.{key} must be {what}, got {value!r}")
    if algo == "PPO":
        rollout = tables[own]["n_steps"] * tables["train"]["n_envs"]
        if tables[own]["batch_size"] > rollout:
            fail(f"ppo.batch_size {tables[own]['batch_size']:,} is larger than a rollout "
                 f"(ppo.n_steps x train.n_envs = {rollout:,}): no minibatch could be drawn")


def _resolve_trainer(tables: dict[str, dict[str, Any]], raw: Mapping[str, Any],
                     base: RunConfig | None, fail: Callable[[str], Any]) -> None:
    """Settle the trainer's table, the policy's extra keywords and [normalize] in place."""
    from . import algorithms

    algo = tables["train"]["algo"]
    own = ALGO_TABLES[algo]
    for name, table in ALGO_TABLES.items():
        if table == own:
            continue
        if raw.get(table):
            fail(f"[{table}] holds {name} settings but train.algo is {algo!r}; set "
                 f"train.algo = {name!r} or move them to [{own}]")
        tables[table] = _defaults(table)  # unused: no leftovers in equality
    if not tables[own]:  # SAC/TD3 newly chosen: every SB3 default, written out
        tables[own] = algorithms.defaults(algo)
    try:
        for key, value in raw.get(own, {}).items():
            if key not in _SCHEMA[own]:
                tables[own][key] = algorithms.check(algo, "algo", f"{own}.{key}", value,
                                                    tuple(_SCHEMA[own]))
        # Every extra policy keyword, also one inherited from a base with another trainer.
        given = {k: v for k, v in raw.get("policy", {}).items() if k not in _SCHEMA["policy"]}
        for key, value in {**tables["policy"], **given}.items():
            if key not in _SCHEMA["policy"]:
                tables["policy"][key] = algorithms.check(algo, "policy", f"policy.{key}",
                                                         value, tuple(_SCHEMA["policy"]))
    except KeywordError as exc:
        fail(str(exc))
    if base is not None and base.algo != algo:  # a switched trainer starts from its defaults
        explicit = set(raw.get(own, {}))
        fresh = algorithms.defaults(algo) if own != "ppo" else _defaults("ppo")
        tables[own] = {**fresh, **{k: v for k, v in tables[own].items() if k in explicit}}
    _check_trainer_ranges(tables, fail)
    if not (tables["normalize"]["obs"] or tables["normalize"]["reward"]):
        tables["normalize"] = _defaults("normalize")


def _resolve_manoeuvres(env: dict[str, Any], given: Mapping[str, Any], base: RunConfig | None,
                        fail: Callable[[str], Any], folder: Path | None) -> None:
    """Resolve the manoeuvre(s) of ``env`` and settle their parameters in place.

    A parameter's value: set here, else inherited from ``base`` if its manoeuvres took it too,
    else the manoeuvre's default (manoeuvres sharing a key must then agree on the default)."""
    label = "env.manoeuvres" if env["manoeuvres"] else "env.manoeuvre"
    classes: dict[str, type[Manoeuvre]] = {}
    for spec in _specs(env):
        try:
            cls = manoeuvre_class(spec, base=folder)
        except ManoeuvreError as exc:
            fail(f"{label}: {exc}")
        if cls.name in classes:
            fail(f"{label} names manoeuvre {cls.name!r} twice; give distinct manoeuvres")
        classes[cls.name] = cls
    canonical = tuple(manoeuvre_spec(c) for c in classes.values())
    if env["manoeuvres"]:
        env["manoeuvres"] = canonical
    else:
        env["manoeuvre"] = canonical[0]
    takes = {n: manoeuvre_params(c, settable_only=True) for n, c in classes.items()}
    used = _used(takes)
    names = " + ".join(classes)
    for key in given:
        if key in _SCHEMA["env"] or key in used:
            continue
        if key in _PUBLISHED_PARAMS:
            takes_text = ", ".join(used) or "no parameters"
            fail(f"env.{key} is not used by {names} (it takes {takes_text})")
        fail(f"unknown key env.{key}; valid keys: {', '.join([*_SCHEMA['env'], *used])}")
    inherited = set(_used(_takes(_specs(base.env)))) if base else set()
    for key in used:
        sharing = [(n, t[key]) for n, t in takes.items() if key in t]
        if key in given:
            env[key] = given[key]
        elif key not in inherited:
            defaults = {repr(p.default) for _, p in sharing}
            if len(defaults) > 1:
                fail(f"env.{key} has different defaults in {', '.join(n for n, _ in sharing)}; "
                     "set it")
            env[key] = sharing[0][1].default
        for name, p in sharing:
            try:
                env[key] = p.convert(env[key])
            except ValueError:
                fail(f"env.{key} must be {p.what} (manoeuvre {name!r}), got {env[key]!r}")
    for key in list(env):
        if key not in _SCHEMA["env"] and key not in used:
            if key in _PUBLISHED_PARAMS:
                env[key] = _PUBLISHED_PARAMS[key].default  # keeps equality free of leftovers
            else:
                del env[key]
    for name, cls in classes.items():  # the manoeuvre's own cross-parameter checks
        try:
            cls(**{k: env[k] for k in takes[name]})
        except ManoeuvreError as exc:
            fail(f"env: {exc}")


def _parse_toml(text: str, where: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{where}: invalid TOML: {e}") from e


def _read(path: str | os.PathLike[str], where: str) -> str:
    from ..files import InputError, read_input_text

    try:  # a byte-order mark (as some Windows editors write) is not part of the text
        return read_input_text(path)
    except InputError as e:
        raise ConfigError(f"{where}: {e.why}") from None


def load_config(path: str | os.PathLike[str], *, where: str | None = None) -> RunConfig:
    """Read and validate a run config file; ``where`` names it in errors (default: the path)."""
    where = str(path) if where is None else where
    return _resolve(_parse_toml(_read(path, where), where), where, None, where,
                    Path(path).resolve().parent)


def _preset_name(name: str) -> str:
    by_key = {p.upper(): p for p in PRESETS}
    key = by_key.get(str(name).upper())
    if key is None:
        raise ConfigError(f"unknown preset {name!r}; valid presets: {', '.join(PRESETS)}")
    return key


def preset_path(name: str) -> Path:
    """The shipped TOML file of preset ``name`` (case-insensitive)."""
    return PRESET_DIR / f"{_preset_name(name)}.toml"


def load_preset(name: str) -> RunConfig:
    """A shipped preset: the published runs A-G and our own (case-insensitive)."""
    return load_config(preset_path(name), where=f"preset {_preset_name(name)}")


def load_preset_env(name: str) -> RunConfig:
    """Preset ``name`` for its environment only: the trainer's and policy's SB3 keywords beyond
    the schema's (``target_kl``, ``log_std_init``, ...) are left out, so registering the presets
    when the package is imported needs no SB3, and so no torch. Not a config to train from."""
    path, where = preset_path(name), f"preset {_preset_name(name)}"
    raw = _parse_toml(_read(path, where), where)
    for table in (*ALGO_TABLES.values(), "policy"):
        if isinstance(raw.get(table), dict):
            raw[table] = {k: v for k, v in raw[table].items() if k in _SCHEMA.get(table, {})}
    return _resolve(raw, where, None, where, path.resolve().parent)


def _csv_waypoints(text: str, where: str) -> list[list[float]]:
    reader = csv.reader(io.StringIO(text))
    pairs: list[list[float]] = []
    header = None
    for row in reader:
        if not any(cell.strip() for cell in row):
            continue  # blank lines
        if header is None:
            header = [cell.strip().lower() for cell in row]
            if header != ["x", "z"]:
                raise ConfigError(f"{where}: the first row must be the header x,z, got {row!r}")
            continue
        try:
            pair = [float(cell) for cell in row]
        except ValueError:
            pair = []
        if len(pair) != 2 or not all(map(math.isfinite, pair)):
            raise ConfigError(
                f"{where}: row {reader.line_num} must be two numbers x,z, got {row!r}"
            )
        pairs.append(pair)
    if header is None:
        raise ConfigError(f"{where}: the first row must be the header x,z; the file is empty")
    return pairs


def load_waypoints(path: str | os.PathLike[str]) -> tuple[tuple[float, float], ...]:
    """Waypoints (x, z) in metres: a CSV file with header ``x,z``, or a list of [x, z] pairs in
    JSON (top level, or under ``waypoints``) or TOML (under ``waypoints``)."""
    where, suffix = str(path), Path(path).suffix.lower()
    if suffix not in (".csv", ".toml", ".json"):
        raise ConfigError(f"{where}: waypoint files must be .csv, .toml or .json")
    text = _read(path, where)
    if suffix == ".csv":
        data: Any = _csv_waypoints(text, where)
    elif suffix == ".toml":
        table = _parse_toml(text, where)
        if set(table) != {"waypoints"}:
            raise ConfigError(f"{where}: expected just the key waypoints, got {sorted(table)}")
        data = table["waypoints"]
    else:
        try:
            data = json.loads(text)
        except ValueError as e:
            raise ConfigError(f"{where}: invalid JSON: {e}") from e
        if isinstance(data, dict) and set(data) == {"waypoints"}:
            data = data["waypoints"]
    if not _WAYPOINTS.test(data):
        raise ConfigError(f"{where}: waypoints must be {_WAYPOINTS.what}, got {data!r}")
    if not data:
        raise ConfigError(f"{where}: no waypoints")
    return _WAYPOINTS.convert(data)


def describe_changes(base: RunConfig, new: RunConfig) -> str:
    """A truthful description of `new`, a modified `base`: the base's, with what differs named.

    Only what defines the task and the learner counts ([env], [policy], the trainer and its
    table, [normalize]); seed, length and
    the other [train] settings are recorded in the run folder anyway. An explicitly changed
    description is kept as given.
    """
    if new.description != base.description:
        return new.description
    changes = []
    old_env, new_env = dict(_env_items(base.env)), dict(_env_items(new.env))
    for key, value in new_env.items():
        if key not in old_env or old_env[key] != value:
            changes.append(f"env.{key} = {_toml(value)}")
    if new.algo != base.algo:
        changes.append(f"train.algo = {_toml(new.algo)}")
    for table in ("policy", ALGO_TABLES[new.algo], "normalize"):
        old, now = getattr(base, table), getattr(new, table)
        if table == ALGO_TABLES[new.algo] and new.algo != base.algo:  # against its defaults
            from .algorithms import defaults

            old = _defaults("ppo") if table == "ppo" else defaults(new.algo)
        changes += [f"{table}.{k} = {_toml(v)}" for k, v in now.items() if old.get(k) != v]
    if not changes:
        return base.description
    label, sep, rest = base.description.partition(": ")
    if sep:
        return f"{label} modified ({'; '.join(changes)}); the preset: {rest}"
    return f"{base.description}, modified ({'; '.join(changes)})"


def preset_env_id(name: str) -> str:
    """The Gymnasium id registered for preset `name`: its env settings as the id's kwargs."""
    label = _preset_name(name)
    return f"jsbsim_mxs/Run{label[:1].upper()}{label[1:]}-v0"  # RunA-v0, RunA-wind-v0, RunRoll-v0


RL_ZOO3_FILE = PRESET_DIR / "rl_zoo3_ppo.yml"


def rl_zoo3_unsupported(cfg: RunConfig) -> list[str]:
    """The settings of `cfg` rl-zoo3's PPO cannot express (none: it has an rl-zoo3 entry)."""
    out = [] if cfg.algo == "PPO" else [f"train.algo = {cfg.algo!r}"]
    out += [f"policy.{k} = 'per_manoeuvre'" for k in ("critic", "actor")
            if cfg.policy[k] == "per_manoeuvre"]
    if cfg.train["advantage_norm"] == "per_manoeuvre":
        out.append("train.advantage_norm = 'per_manoeuvre'")
    if cfg.train["reward_scale"]:
        out.append("train.reward_scale")
    return out


def rl_zoo3_yaml() -> str:
    """rl-zoo3 hyperparameters for every preset it can express (PPO, network, budget, the
    linear learning-rate schedule, VecNormalize), as YAML; the others are named in comments."""
    lines = [
        "# rl-zoo3 hyperparameters of the presets, one entry per registered env id (the",
        "# presets rl-zoo3 cannot express are listed at the end). Generated from",
        "# jsbsim_mxs/presets/*.toml by `python tools/rl_zoo3_yaml.py` (a test checks they",
        "# agree); the env settings are the ids' own kwargs. Use with (from any folder):",
        "#   python -m rl_zoo3.train --algo ppo --env jsbsim_mxs/RunE-v0 \\",
        "#       --gym-packages jsbsim_mxs \\",
        "#       -conf \"$(python -c 'import jsbsim_mxs.training.config as c; "
        "print(c.RL_ZOO3_FILE)')\"",
    ]
    skipped = []
    for name in PRESETS:
        cfg = load_preset(name)
        unsupported = rl_zoo3_unsupported(cfg)
        if unsupported:
            skipped.append(f"#   {preset_env_id(name)}: {', '.join(unsupported)}")
            continue
        layers = [cfg.policy["width"]] * cfg.policy["depth"]
        activation = {"tanh": "nn.Tanh", "relu": "nn.ReLU"}[cfg.policy["activation"]]
        extra = "".join(f", {k}={v!r}" for k, v in cfg.policy.items()
                        if k not in _SCHEMA["policy"])
        lines += ["", f"{preset_env_id(name)}:  # {cfg.description}",
                  f"  n_envs: {cfg.train['n_envs']}",
                  f"  n_timesteps: {cfg.train['timesteps']}",
                  "  policy: 'MlpPolicy'"]
        for key, value in cfg.ppo.items():
            if key == "learning_rate" and cfg.train["lr_schedule"] == "linear":
                value = f"lin_{value!r}"  # rl-zoo3's linear schedule, from value to 0
            lines.append(f"  {key}: {value!r}")
        if cfg.normalized:
            n = cfg.normalize
            lines.append(f"  normalize: \"dict(norm_obs={n['obs']}, norm_reward={n['reward']}, "
                         f"clip_obs={n['clip_obs']!r}, clip_reward={n['clip_reward']!r}, "
                         f"epsilon={n['epsilon']!r})\"")
        lines.append(f"  policy_kwargs: \"dict(net_arch=dict(pi={layers}, vf={layers}), "
                     f"activation_fn={activation}{extra})\"")
    if skipped:
        lines += ["", "# Not expressible in rl-zoo3 (train them with jsbsim-mxs train --preset "
                  "NAME):", *skipped]
    return "\n".join(lines) + "\n"
