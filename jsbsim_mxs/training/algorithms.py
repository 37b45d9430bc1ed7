"""The trainers a run can choose (SB3's PPO, SAC and TD3) and the keywords a config passes them.

A config's trainer table (``[ppo]``, ``[sac]``, ``[td3]``) and ``[policy]`` hold keyword
arguments of the algorithm's and its policy's constructors. They are checked here against SB3's
own signatures (``inspect.signature``), so whatever the installed SB3 takes, a config can set,
and a misspelt key is an error naming the valid ones rather than a TypeError minutes into a run.
A value must fit the parameter's annotation in a form TOML can write (a number, a bool, a string,
a list, a table); keywords that take Python objects (classes, schedules, devices) cannot be set
from a file, and those the trainer sets itself (env, seed, the network shape, ...) are refused
with a pointer to where they are set. Two exceptions: ``action_noise`` (SAC, TD3) is a number,
the sigma of Gaussian noise added to the [-1, 1] action while exploring; and PPO's
``policy.log_std_init`` may also be a list, one initial log standard deviation per action
(SB3 takes one for all), set on the policy after SB3 builds it.

SB3 (and so torch) is imported only when a config needs these checks: the published presets use
just the ten PPO keys the config schema knows and load without it.
"""

from __future__ import annotations

import functools
import inspect
import math
import types
import typing
from typing import Any

ALGORITHMS = ("PPO", "SAC", "TD3")
OFF_POLICY = ("SAC", "TD3")  # replay buffer, train_freq; no rollouts
NOISE_KEY = "action_noise"
LOG_STD_KEY = "log_std_init"
# Keywords the trainer sets itself, and where a config sets them instead.
_OWN_ALGO = {"policy": "MlpPolicy, always", "env": "the run's env", "seed": "train.seed",
             "verbose": "the trainer", "device": "the trainer (CPU)",
             "tensorboard_log": "the run folder (tb/)", "policy_kwargs": "the [policy] table",
             "_init_setup_model": "the trainer"}
_OWN_POLICY = {"observation_space": "the env", "action_space": "the env",
               "lr_schedule": "the trainer's learning_rate", "net_arch": "policy.depth and "
               "policy.width", "activation_fn": "policy.activation",
               "use_sde": "the trainer's table (e.g. ppo.use_sde)"}


class LinearSchedule:
    """A learning rate falling linearly from ``start`` to 0 over the run (``train.lr_schedule =
    "linear"``). SB3 calls it with the fraction of the run still to go; a class, not a lambda,
    so a saved model names it and loads back the same."""

    def __init__(self, start: float) -> None:
        self.start = start

    def __call__(self, progress_remaining: float) -> float:
        return self.start * progress_remaining

    def __repr__(self) -> str:
        return f"LinearSchedule({self.start!r})"


def normalize_advantages_per_manoeuvre(buffer: Any, n_manoeuvres: int) -> None:
    """Normalise a PPO rollout's advantages to mean 0, spread 1 within each demanded manoeuvre
    (read from the one-hot, the last `n_manoeuvres` observation elements), in place, after the
    returns are computed (they stay as they are: the value targets do not change).

    With `normalize.obs` the buffer holds normalised observations, and the largest element still
    names the manoeuvre: VecNormalize maps each element x to (x - mean) / scale, clipped
    symmetrically, and the running mean of a one-hot element lies in [0, 1) (its prior of 0
    keeps it below 1), so the demanded element comes out positive and the others at most 0.

    SB3 normalises per minibatch across everything in it: with one network for a hover (terminal
    reward 0..100) and a descent (-1000 when a limit breaks), the descent's spread sets the scale
    and the hover's advantages shrink to almost nothing. A manoeuvre seen in a single step of the
    rollout gets advantage 0 (no spread to normalise by)."""
    import numpy as np

    obs = np.asarray(buffer.observations)
    which = np.argmax(obs[..., obs.shape[-1] - n_manoeuvres:], axis=-1)
    adv = buffer.advantages
    for m in range(n_manoeuvres):
        sel = which == m
        if sel.sum() > 1:
            a = adv[sel]
            adv[sel] = (a - a.mean()) / (a.std() + 1e-8)
        else:
            adv[sel] = 0.0


#: SB3's ActorCriticPolicy parameter names of the critic; the rest (mlp_extractor.policy_net,
#: action_net, log_std) are the actor's. MlpPolicy's features extractor (Flatten) has none.
_CRITIC_PREFIXES = ("mlp_extractor.value_net.", "value_net.")


def clip_per_network(model: Any, max_norm: float) -> None:
    """Clip a PPO model's gradient to `max_norm` in the actor and in the critic separately
    (``train.grad_clip = "per_network"``), instead of SB3's one clip over every parameter.

    SB3 scales the whole gradient down when its norm passes ``max_grad_norm``. A descent's value
    errors run to 1e3-1e5 in a batch with a -1000 limit break, so the critic's gradient sets that
    norm and the actor's step is scaled to almost nothing (PPO's approximate KL and clip
    fraction read 0 for those updates): the policy stands still exactly when it has crashed.
    The two networks share no weight, so each is clipped by its own norm. SB3's own clip is
    made a no-op (``max_grad_norm = inf``: a factor of exactly 1) and the clips run in a
    pre-step hook of the policy's optimizer; call once per model, after building or loading."""
    import torch  # heavy, and only a training's

    optimizer = model.policy.optimizer
    if getattr(optimizer, "_jsbsim_mxs_per_network_clip", False):
        return
    named = list(model.policy.named_parameters())
    critic = [p for n, p in named if n.startswith(_CRITIC_PREFIXES)]
    actor = [p for n, p in named if not n.startswith(_CRITIC_PREFIXES)]
    if not critic or not actor or any(n.startswith("features_extractor.") for n, _ in named):
        raise ValueError("train.grad_clip = 'per_network' needs separate actor and critic "
                         "networks with no shared weights")

    def clip(_optimizer: Any, _args: Any, _kwargs: Any) -> None:
        torch.nn.utils.clip_grad_norm_(actor, max_norm)
        torch.nn.utils.clip_grad_norm_(critic, max_norm)

    model.max_grad_norm = math.inf
    optimizer.register_step_pre_hook(clip)
    optimizer._jsbsim_mxs_per_network_clip = True


class KeywordError(ValueError):
    """A keyword a config cannot pass to SB3; the message starts with the dotted key."""


def model_class(algo: str) -> type:
    import stable_baselines3 as sb3

    return getattr(sb3, algo)


@functools.cache
def _params(algo: str, kind: str) -> dict[str, inspect.Parameter]:
    cls = model_class(algo)
    if kind == "policy":
        cls = cls.policy_aliases["MlpPolicy"]
    return {k: p for k, p in inspect.signature(cls.__init__).parameters.items()
            if k != "self" and p.kind is p.POSITIONAL_OR_KEYWORD}


def _fits(value: Any, ann: Any) -> tuple[bool, Any]:
    """Whether a TOML value fits an annotation, and the value as SB3 takes it."""
    if ann is inspect.Parameter.empty or ann is Any:
        return True, value
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            if arg is not type(None):
                ok, out = _fits(value, arg)
                if ok:
                    return True, out
        return False, None
    if ann is bool:
        return isinstance(value, bool), value
    if ann is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    if ann is float:
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
              and math.isfinite(value))
        return ok, float(value) if ok else None
    if ann is str:
        return isinstance(value, str), value
    if origin is tuple and args and Ellipsis not in args:
        if not isinstance(value, (list, tuple)) or len(value) != len(args):
            return False, None
        pairs = [_fits(v, a) for v, a in zip(value, args, strict=True)]
        return all(ok for ok, _ in pairs), tuple(v for _, v in pairs)
    if ann is dict or origin is dict:
        return isinstance(value, dict), dict(value) if isinstance(value, dict) else None
    return False, None


def _what(ann: Any) -> str | None:
    """What a TOML value must be to fit ``ann`` (None: nothing TOML can write does)."""
    origin, args = typing.get_origin(ann), typing.get_args(ann)
    if origin in (typing.Union, types.UnionType):
        parts = [w for a in args if a is not type(None) and (w := _what(a))]
        return " or ".join(parts) if parts else None
    simple = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
    if ann in simple:
        return simple[ann]
    if origin is tuple and args and Ellipsis not in args:
        inner = [_what(a) for a in args]
        return None if None in inner else f"a list [{', '.join(inner)}]"  # type: ignore[arg-type]
    if ann is dict or origin is dict:
        return "a table"
    if ann is inspect.Parameter.empty or ann is Any:
        return "any value"
    return None


def settable(algo: str, kind: str) -> list[str]:
    """The keywords of the algorithm (``kind`` "algo") or its policy ("policy") a config sets."""
    own = _OWN_ALGO if kind == "algo" else _OWN_POLICY
    out = [k for k, p in _params(algo, kind).items()
           if k not in own and (_what(p.annotation) is not None
                                or (kind == "algo" and k == NOISE_KEY))]
    return out


def check(algo: str, kind: str, dotted: str, value: Any, extra_valid: tuple[str, ...] = ()
          ) -> Any:
    """``value`` for keyword ``dotted`` ("ppo.target_kl", "policy.log_std_init"), as SB3 takes
    it; KeywordError saying why not."""
    key = dotted.partition(".")[2]
    params = _params(algo, kind)
    owner = f"{algo}'s policy" if kind == "policy" else algo
    own = _OWN_ALGO if kind == "algo" else _OWN_POLICY
    valid = ", ".join([*extra_valid, *(k for k in settable(algo, kind) if k not in extra_valid)])
    if key in own:
        raise KeywordError(f"{dotted} is set by {own[key]}, not here; valid keys: {valid}")
    if key not in params:
        raise KeywordError(f"unknown key {dotted} (not a keyword of {owner}); valid keys: {valid}")
    if kind == "algo" and key == NOISE_KEY:
        ok = (isinstance(value, (int, float)) and not isinstance(value, bool)
              and math.isfinite(value) and value >= 0)
        if not ok:
            raise KeywordError(f"{dotted} must be a number >= 0 (the sigma of Gaussian noise on "
                               f"the [-1, 1] action), got {value!r}")
        return float(value)
    ann = params[key].annotation
    if kind == "policy" and key == LOG_STD_KEY and isinstance(value, list):
        ok = bool(value) and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                 and math.isfinite(v) for v in value)
        if not ok:
            raise KeywordError(f"{dotted} must be a number or a list of numbers (one per "
                               f"action), got {value!r}")
        return [float(v) for v in value]
    what = _what(ann)
    if what is None:
        raise KeywordError(f"{dotted} takes a Python object ({ann}), which a config cannot "
                           f"hold; valid keys: {valid}")
    ok, out = _fits(value, ann)
    if not ok:
        raise KeywordError(f"{dotted} must be {what}, got {value!r}")
    return out


def defaults(algo: str) -> dict[str, Any]:
    """SB3's defaults of the algorithm's settable keywords, those a TOML file can write (not
    None), in signature order: what a ``[sac]``/``[td3]`` table resolves to."""
    out = {}
    for key in settable(algo, "algo"):
        default = _params(algo, "algo")[key].default
        if default is inspect.Parameter.empty or default is None:
            continue
        ok, value = _fits(default, _params(algo, "algo")[key].annotation)
        if ok:
            out[key] = value
    return out


def build_model(algo: str, venv: Any, kwargs: dict[str, Any], *, seed: int,
                tensorboard_log: str) -> Any:
    """The SB3 model of a new run on the CPU, ``kwargs`` from the config; the policy is
    ``kwargs["policy"]`` if given (a class), else MlpPolicy."""
    kwargs = dict(kwargs)
    policy = kwargs.pop("policy", "MlpPolicy")
    per_action = kwargs.get("policy_kwargs", {}).get(LOG_STD_KEY)
    if isinstance(per_action, (list, tuple)):
        n = math.prod(venv.action_space.shape)
        if len(per_action) != n:
            raise KeywordError(f"policy.{LOG_STD_KEY} lists {len(per_action)} values; this "
                               f"env has {n} actions")
        kwargs["policy_kwargs"] = {**kwargs["policy_kwargs"], LOG_STD_KEY: 0.0}
    if NOISE_KEY in kwargs:
        import numpy as np
        from stable_baselines3.common.noise import NormalActionNoise

        n = int(np.prod(venv.action_space.shape))
        kwargs[NOISE_KEY] = NormalActionNoise(np.zeros(n), kwargs[NOISE_KEY] * np.ones(n))
    model = model_class(algo)(policy, venv, seed=seed, device="cpu", verbose=0,
                              tensorboard_log=tensorboard_log, **kwargs)
    if isinstance(per_action, (list, tuple)):
        import torch  # heavy, and only a training's

        log_std = getattr(model.policy, "log_std", None)
        if not isinstance(log_std, torch.nn.Parameter) or log_std.shape != (len(per_action),):
            raise KeywordError(f"policy.{LOG_STD_KEY} as a list sets PPO's Gaussian noise, one "
                               "value per action; this policy has no such vector (gSDE?)")
        with torch.no_grad():
            log_std.copy_(torch.as_tensor(per_action, dtype=log_std.dtype))
    return model
