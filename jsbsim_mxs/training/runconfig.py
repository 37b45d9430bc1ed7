"""`RunConfig`, a validated run: resolving a config's tables on the schema
(`jsbsim_mxs.training.schema`) or on a base config, writing it back as TOML, and describing what
a change changed."""

from __future__ import annotations

import os
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..envs.env import MXSEnv
from ..envs.env6 import MXS6Env
from ..envs.options import AIRSPEED_RANGE, TRAINING_ONLY_KEYS
from ..envs.options import NAMES as OPTION_NAMES  # options share a namespace with parameters
from ..files import InputError, read_input_text
from ..manoeuvres import (
    Manoeuvre,
    ManoeuvreError,
    manoeuvre_class,
    manoeuvre_params,
    manoeuvre_spec,
)
from . import algorithms
from .algorithms import KeywordError, LinearSchedule, defaults
from .schema import (
    _DESCRIPTION,
    _OPEN_TABLES,
    _PUBLISHED_PARAMS,
    _SCHEMA,
    ALGO_TABLES,
    PUBLISHED_AIRSPEEDS,
    TRAIN_WRITTEN_WHEN_SET,
    ConfigError,
    _defaults,
    _env_items,
    _is_num,
    _Rule,
    _seq,
    _specs,
    _takes,
    _used,
)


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

    def env_kwargs(self, training: bool = False) -> dict[str, Any]:
        """Keyword arguments for ``gymnasium.make(self.env_id(), **kwargs)``: of the episodes
        the policy is flown in, or with `training` of those it trains on (which add the
        training-only options, a curriculum such as ``spin_lead``)."""
        return {k: v for k, v in _env_items(self.env)
                if k != "six_dof" and (training or k not in TRAINING_ONLY_KEYS)}

    def env_id(self) -> str:
        """The registered environment this run flies: MXS-v0, or MXS6-v0 with ``six_dof``."""
        return "jsbsim_mxs/MXS6-v0" if self.env["six_dof"] else "jsbsim_mxs/MXS-v0"

    def env_class(self) -> type:
        """MXSEnv, or MXS6Env with ``six_dof``; build it from ``env_kwargs()`` or a variant."""
        if self.env["six_dof"]:
            return MXS6Env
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
            table["learning_rate"] = LinearSchedule(float(table["learning_rate"]))
        if self.per_manoeuvre_advantages:  # the trainer normalises them, per manoeuvre
            table["normalize_advantage"] = False
        policy_kwargs = {"net_arch": net_arch, "activation_fn": activation, **extra}
        if "per_manoeuvre" in (self.policy["critic"], self.policy["actor"]):
            from .critics import PerManoeuvrePolicy  # heavy: torch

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
                         if k not in TRAIN_WRITTEN_WHEN_SET or v != _SCHEMA["train"][k][0]
                         or (k.startswith("imitate_") and values["imitate"])]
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
    if tables["train"]["until_success"] and not tables["train"]["eval_every"]:
        fail("train.until_success stops at an evaluation during training: it needs "
             "train.eval_every > 0")
    if tables["train"]["grad_clip"] == "per_network" and tables["train"]["algo"] != "PPO":
        fail(f"train.grad_clip = 'per_network' is for PPO (ppo.max_grad_norm); this run's "
             f"train.algo is {tables['train']['algo']}")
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
}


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

    A parameter's value: set here, else inherited from ``base`` if a manoeuvre of ``base``
    that is also flown here took it, else the manoeuvre's default (manoeuvres sharing a key
    must then agree on the default)."""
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
        head = key.split(".")[0]
        if head != key and head in _SCHEMA["env"]:  # --set env.airframe_randomisation.mass=...
            fail(f"env.{key}: env.{head} is set whole, as a TOML inline table: "
                 f"--set 'env.{head}={{...}}'")
        fail(f"unknown key env.{key}; valid keys: {', '.join([*_SCHEMA['env'], *used])}")
    # only from manoeuvres flown here too (roll's level_deg is not spin_recovery's)
    base_takes = _takes(_specs(base.env)) if base else {}
    inherited = set(_used({n: t for n, t in base_takes.items() if n in classes}))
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
    try:  # a byte-order mark (as some Windows editors write) is not part of the text
        return read_input_text(path)
    except InputError as e:
        raise ConfigError(f"{where}: {e.why}") from None


_LEARNER_TRAIN_KEYS = ("n_envs", "lr_schedule", "advantage_norm", "reward_scale", "init_from",
                       "grad_clip", "imitate", "imitate_episodes", "imitate_rounds",
                       "imitate_keep", "imitate_keep_schedule")


def describe_changes(base: RunConfig, new: RunConfig) -> str:
    """A truthful description of `new`, a modified `base`: the base's, with what differs named.

    Only what defines the task and the learner counts ([env], [policy], the trainer and its
    table, [normalize], and of [train] the env count, learning-rate schedule, advantage
    normalisation, reward scale, warm start and gradient clipping); seed, length and the other
    [train] settings are recorded in the run folder anyway. An explicitly changed description
    is kept as given.
    """
    if new.description != base.description:
        return new.description
    changes = []
    old_env, new_env = dict(_env_items(base.env)), dict(_env_items(new.env))
    for key, value in new_env.items():
        if key not in old_env or old_env[key] != value:
            changes.append(f"env.{key} = {_toml(value)}")
    for key in sorted(old_env.keys() - new_env.keys()):  # an option set back to its default
        if key in OPTION_NAMES:  # (a dropped manoeuvre parameter is no change to report)
            changes.append(f"env.{key} = {_toml(new.env[key])}")
    if new.algo != base.algo:
        changes.append(f"train.algo = {_toml(new.algo)}")
    # of [train], what changes the learner rather than how long or where it runs
    changes += [f"train.{k} = {_toml(new.train[k])}" for k in _LEARNER_TRAIN_KEYS
                if new.train.get(k) != base.train.get(k)]
    for table in ("policy", ALGO_TABLES[new.algo], "normalize"):
        old, now = getattr(base, table), getattr(new, table)
        if table == ALGO_TABLES[new.algo] and new.algo != base.algo:  # against its defaults
            old = _defaults("ppo") if table == "ppo" else defaults(new.algo)
        changes += [f"{table}.{k} = {_toml(v)}" for k, v in now.items() if old.get(k) != v]
    if not changes:
        return base.description
    label, sep, rest = base.description.partition(": ")
    if sep:
        return f"{label} modified ({'; '.join(changes)}); the preset: {rest}"
    return f"{base.description}, modified ({'; '.join(changes)})"
