"""How a trained run fares under disturbances: fly a ladder of wind, start-noise and
uncertainty levels.

A *level* is a name, a wind SPEC for `MXSEnv` (steady wind, a 1-cosine gust, turbulence; empty
for calm air), start-noise half-ranges (`airspeed_noise`, `alpha_noise`, `gamma_noise`) and any
of the env's other disturbance options (`jsbsim_mxs.envs.options.LADDER_KEYS`: an uncertain
`airframe` or its randomisation, `latency`, `sensor_noise`, `sensor_bias`, the named
`condition = "outdoor"`). Every level replaces the run's own values of all of them, so every
agent meets the same ladder. Each level flies the same seeded episodes (seed, seed + 1, ...) of
every manoeuvre the run flies, with the deterministic policy; the episodes of a level fly in
lockstep, one policy call per step on the batch of observations (`policy.DeterministicPolicy`, whose
action for a row does not depend on the batch, so a lockstep episode equals the same episode
flown alone by `evaluate.fly_episode`). A level with nothing random in it (no turbulence, no
start noise) is flown once per manoeuvre and that episode counted for every seed: the env draws
from its seed only for turbulence and start noise (manoeuvres have no generator), so those
episodes would be identical, bit for bit (`tests/test_robustness.py` checks it).

Outputs, in RUN/robustness/: `robustness.json` (per level and manoeuvre: success rate, terminal
reward quartiles, end reasons), `robustness.csv` (one row per episode) and `robustness.png`.

A ladder file (TOML) lists the levels in order. The named ladders are files too:
`jsbsim_mxs/data/ladder.toml` (`default`: each disturbance on its own, then the outdoor
condition) and `jsbsim_mxs/data/ladder_outdoor.toml` (`outdoor`: calm, light and moderate
turbulence, outdoor), to copy and edit:

    [[level]]
    name = "headwind 3 m/s"
    wind = { steady = { north = -3.0, down = 0.0 } }

    [[level]]
    name = "start noise"
    start_noise = { airspeed_noise = 1.0, alpha_noise = 0.2 }

    [[level]]
    name = "mass +10%"
    airframe = { mass = 1.1 }
"""

from __future__ import annotations

import copy
import csv
import io
import json
import math
import os
import sys
import tempfile
from collections import Counter
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..envs.options import BY_NAME, LADDER_KEYS
from ..flight.sim import FLIGHTS_REVISION
from ..training import runs

DATA = Path(__file__).resolve().parent.parent / "data"
LADDER_FILE = DATA / "ladder.toml"
#: The named ladders of `jsbsim-mxs robustness --ladder NAME`.
LADDER_FILES = {"default": LADDER_FILE, "outdoor": DATA / "ladder_outdoor.toml"}
#: The robust recipes' bar (issue 24): the least success rate per level, over 50 seeded
#: episodes of the deterministic policy, that a run must reach on every level to count.
ROBUST_BAR = {"turbulence light": 0.9, "turbulence moderate": 0.8, "outdoor": 0.8}
OUT_DIR = "robustness"
BATCH = 50  # envs flown in lockstep at most (each holds a JSBSim instance)

NOISE_KEYS = tuple(k for k in LADDER_KEYS if k.endswith("_noise") and k != "sensor_noise")
#: The level's other env options (the uncertainty ones); wind has its own field.
UNCERTAINTY_KEYS = tuple(k for k in LADDER_KEYS
                         if k not in (*NOISE_KEYS, "wind", "wind_randomisation"))
CSV_COLUMNS = ("level", "manoeuvre", "seed", "success", "terminal_reward", "end_reason",
               "steps")


class LadderError(ValueError):
    """A ladder file or a request that cannot be flown; the message names the file and key."""


@dataclass(frozen=True)
class Level:
    name: str
    wind: dict[str, dict[str, Any]] = field(default_factory=dict)  # MXSEnv wind SPEC; {} calm
    start_noise: dict[str, float] = field(default_factory=dict)
    env: dict[str, Any] = field(default_factory=dict)  # UNCERTAINTY_KEYS, checked values

    @property
    def seeded(self) -> bool:
        """Whether the level's episodes depend on their seed (turbulence, start noise, or a
        drawn airframe, latency or sensor error)."""
        lat = self.env.get("latency", 0)
        return ("turbulence" in self.wind or any(v != 0 for v in self.start_noise.values())
                or any(self.env.get(k) for k in ("airframe_randomisation", "sensor_noise",
                                                 "sensor_bias", "condition"))
                or (isinstance(lat, list) and lat[0] != lat[1]))

    def to_json(self) -> dict[str, Any]:
        out = {"name": self.name, "wind": self.wind,
               "start_noise": {k: self.start_noise.get(k, 0.0) for k in NOISE_KEYS}}
        if self.env:
            out["env"] = self.env
        return out


# --- ladder files ------------------------------------------------------------------------------
def _number(where: str, value: Any, ok: Callable[[float], bool], what: str) -> float:
    if (isinstance(value, bool) or not isinstance(value, (int, float))
            or not math.isfinite(value) or not ok(value)):
        raise LadderError(f"{where} must be {what}, got {value!r}")
    return float(value)


def _table(where: str, value: Any, allowed: Sequence[str]) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise LadderError(f"{where} must be a table, got {value!r}")
    unknown = sorted(set(value) - set(allowed))
    if unknown:
        raise LadderError(f"{where}: unknown key {unknown[0]!r}; allowed: {', '.join(allowed)}")
    return value


def parse_wind(where: str, value: Any) -> dict[str, dict[str, Any]]:
    """Check a wind SPEC by the environment's own rules (`jsbsim_mxs.aero.wind`) and write it out in
    full: every component, the gust's times, the turbulence model and height."""
    from ..aero.wind import parse_wind as env_parse_wind

    try:
        return env_parse_wind(value, where).to_spec()
    except ValueError as exc:
        raise LadderError(str(exc)) from None


def parse_levels(data: Any, source: str) -> tuple[Level, ...]:
    """Levels from a parsed ladder file (`{"level": [{name, wind, start_noise}, ...]}`)."""
    top = _table(source, data, ("level",))
    items = top.get("level")
    if not isinstance(items, list) or not items:
        raise LadderError(f"{source}: needs at least one [[level]] table")
    levels: list[Level] = []
    for i, item in enumerate(items):
        where = f"{source}: level[{i}]"
        t = _table(where, item, ("name", "wind", "start_noise", *UNCERTAINTY_KEYS))
        name = t.get("name")
        if not isinstance(name, str) or not name.strip():
            raise LadderError(f"{where}.name must be a non-empty string, got {name!r}")
        where = f"{source}: level {name!r}"
        if any(lv.name == name for lv in levels):
            raise LadderError(f"{where}: the name is used twice")
        wind = parse_wind(f"{where}: wind", t.get("wind", {}))
        noise_in = _table(f"{where}: start_noise", t.get("start_noise", {}), NOISE_KEYS)
        # Finite and >= 0 here; the env checks the upper limits against the run's airspeed.
        noise = {k: _number(f"{where}: start_noise.{k}", v, lambda x: x >= 0,
                            "a half-range >= 0") for k, v in noise_in.items()}
        env = {}
        for key in UNCERTAINTY_KEYS:
            if key in t:
                try:
                    env[key] = BY_NAME[key].check(t[key], f"{where}: {key}")
                except ValueError as exc:
                    raise LadderError(str(exc)) from None
        levels.append(Level(name, wind, noise, env))
    return tuple(levels)


def load_levels(path: str | os.PathLike[str]) -> tuple[Level, ...]:
    """The levels of a ladder file, or of a named ladder (`LADDER_FILES`)."""
    from ..files import InputError, read_input_toml

    path = LADDER_FILES.get(str(path), Path(path))
    try:
        data = read_input_toml(path)
    except InputError as exc:
        raise LadderError(str(exc)) from None
    return parse_levels(data, str(path))


# --- flying ------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Episode:
    level: str
    manoeuvre: str
    seed: int
    success: bool
    terminal_reward: float
    end_reason: str
    steps: int


def level_env_kwargs(run_kwargs: dict[str, Any], level: Level) -> dict[str, Any]:
    """The run's env settings with its disturbances replaced by the level's."""
    kwargs = {k: v for k, v in run_kwargs.items() if k not in LADDER_KEYS}
    kwargs.update({k: level.start_noise.get(k, 0.0) for k in NOISE_KEYS})
    kwargs.update(copy.deepcopy(level.env))
    return kwargs


def reset_options(level: Level, manoeuvre: str, multi: bool) -> dict[str, Any]:
    options: dict[str, Any] = {"manoeuvre": manoeuvre} if multi else {}
    if level.wind:
        options["wind"] = copy.deepcopy(level.wind)
    return options


def fly_lockstep(policy: Any, envs: Sequence[Any], seeds: Sequence[int],
                 options: dict[str, Any], on_done: Callable[[], None] = lambda: None
                 ) -> list[tuple[bool, float, str, int]]:
    """Fly one episode per env (env i with seed i) in lockstep; (success, terminal reward, end
    reason, steps) each. One `policy.actions` call per step on the running episodes."""
    obs = np.stack([env.reset(seed=s, options=copy.deepcopy(options))[0]
                    for env, s in zip(envs, seeds, strict=True)])
    results: list[Any] = [None] * len(envs)
    steps = [0] * len(envs)
    running = list(range(len(envs)))
    while running:
        actions = policy.actions(obs[running])
        still = []
        for row, i in enumerate(running):
            o, reward, terminated, truncated, info = envs[i].step(actions[row])
            steps[i] += 1
            if terminated or truncated:
                results[i] = (bool(info["success"]), float(reward), str(info["end_reason"]),
                              steps[i])
                on_done()
            else:
                obs[i] = o
                still.append(i)
        running = still
    return results


def _stats(episodes: list[Episode]) -> dict[str, Any]:
    r = np.array([e.terminal_reward for e in episodes])
    q1, med, q3 = (float(v) for v in np.percentile(r, [25, 50, 75]))
    wins = sum(e.success for e in episodes)
    return {"episodes": len(episodes), "successes": wins, "success_rate": wins / len(episodes),
            "terminal_reward": {"min": float(r.min()), "q1": q1, "median": med, "q3": q3,
                                "max": float(r.max()), "mean": float(r.mean())},
            "end_reasons": dict(sorted(Counter(e.end_reason for e in episodes).items())),
            "steps_median": float(np.median([e.steps for e in episodes]))}


#: The default ladder, as its file declares it.
DEFAULT_LADDER: tuple[Level, ...] = load_levels(LADDER_FILE)


def run_ladder(run: str | os.PathLike[str], levels: Sequence[Level] = DEFAULT_LADDER, *,
               episodes: int = 50, seed: int = 0, source: str = "default ladder",
               progress: bool = True, exhaustive: bool = False, best: bool = False
               ) -> tuple[dict[str, Any], list[Episode]]:
    """Fly the ladder; returns the robustness.json content and the episodes (nothing written).
    ``exhaustive`` flies every episode of the levels without randomness too. With ``best`` the
    run's best_model.zip flies instead of model.zip (the controller of a recipe that keeps its
    best evaluated model)."""
    from ..training.train import load_run_config
    from .evaluate import load_model
    from .lockstep import DeterministicPolicy, PolicyError

    _check_ladder_arguments(levels, episodes, seed, source)
    run = Path(run)
    cfg = load_run_config(run)
    name = runs.BEST_MODEL if best else runs.MODEL
    model = load_model(run, name)
    try:
        policy = DeterministicPolicy(model)
    except PolicyError as exc:
        raise runs.RunError(f"{run / name}: {exc}") from None
    pool = _EnvPool(cfg.env_kwargs(), cfg.env_class(), model, run / name, run / "config.toml")
    manoeuvres, multi = _check_levels(levels, pool, seed, source)

    from tqdm import tqdm

    seeds = list(range(seed, seed + episodes))
    bar = tqdm(total=len(levels) * len(manoeuvres) * episodes, unit="episode",
               disable=not progress, file=sys.stderr, dynamic_ncols=True)
    flown: list[Episode] = []
    out_levels = []
    try:
        for lv in levels:
            per_m = {}
            for m in manoeuvres:
                bar.set_description(f"{lv.name} · {m}" if multi else lv.name)
                eps = _fly_level(policy, pool, lv, m, multi, seeds, exhaustive, bar)
                per_m[m] = _stats(eps)
                flown += eps
            out_levels.append({**lv.to_json(), "manoeuvres": per_m})
    finally:
        bar.close()
    result = {"run": run.resolve().name, "model": name, "deterministic": True,
              "flights_revision": FLIGHTS_REVISION,
              "episodes": episodes, "seeds": [seeds[0], seeds[-1]], "levels_source": source,
              "manoeuvres": list(manoeuvres), "levels": out_levels}
    return result, flown


def _check_ladder_arguments(levels: Sequence[Level], episodes: int, seed: int,
                            source: str) -> None:
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise LadderError(f"episodes must be an integer >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise LadderError(f"seed must be an integer >= 0, got {seed!r}")
    if not levels:
        raise LadderError(f"{source}: no levels")


class _EnvPool:
    """Envs by their settings, built as needed and reused across levels: levels that differ
    only in their start noise (a reset option) fly the same envs."""

    def __init__(self, run_kwargs: dict[str, Any], env_class: type, model: Any, model_path: Path,
                 config_path: Path) -> None:
        self.run_kwargs, self.env_class, self.model = run_kwargs, env_class, model
        self.model_path, self.config_path = model_path, config_path
        self.pools: dict[str, list[Any]] = {}  # env kwargs (JSON) -> envs

    def envs(self, level: Level, n: int) -> list[Any]:
        """At least `n` envs of `level`'s settings (the first `n` are the ones to fly)."""
        kwargs = level_env_kwargs(self.run_kwargs, level)
        key = json.dumps(kwargs, sort_keys=True, default=str)
        envs = self.pools.setdefault(key, [])
        while len(envs) < n:
            envs.append(self.env_class(**kwargs))
        if envs[0].observation_space.shape != self.model.observation_space.shape:
            raise runs.RunError(
                f"{self.model_path}: observation has {self.model.observation_space.shape}"
                f" elements but {self.config_path} makes {envs[0].observation_space.shape}: "
                "model and config do not belong together")
        return envs


def _check_levels(levels: Sequence[Level], pool: _EnvPool, seed: int,
                  source: str) -> tuple[Sequence[str], bool]:
    """Put every level through the env's own checks (start noise against the run's airspeed,
    the wind) before anything is flown; the run's manoeuvres and whether it has several."""
    for lv in levels:
        try:
            env = pool.envs(lv, 1)[0]
            env.reset(seed=seed, options=reset_options(lv, env.manoeuvre_names[0], env.multi))
        except ValueError as exc:
            if isinstance(exc, runs.RunError):
                raise
            raise LadderError(f"{source}: level {lv.name!r}: {exc}") from None
    return env.manoeuvre_names, env.multi


def _fly_level(policy: Any, pool: _EnvPool, lv: Level, manoeuvre: str, multi: bool,
               seeds: list[int], exhaustive: bool, bar: Any) -> list[Episode]:
    """The episodes of one level and manoeuvre, in lockstep batches of BATCH envs. A level
    without randomness flies once, its episode standing for every seed (unless exhaustive)."""
    options = reset_options(lv, manoeuvre, multi)
    eps: list[Episode] = []
    if not lv.seeded and not exhaustive:
        res = fly_lockstep(policy, pool.envs(lv, 1)[:1], seeds[:1], options)[0]
        eps = [Episode(lv.name, manoeuvre, s, *res) for s in seeds]
        bar.update(len(seeds))
        return eps
    for start in range(0, len(seeds), BATCH):
        chunk = seeds[start:start + BATCH]
        envs = pool.envs(lv, len(chunk))[:len(chunk)]
        for s, res in zip(chunk, fly_lockstep(policy, envs, chunk, options,
                                              lambda: bar.update(1)), strict=True):
            eps.append(Episode(lv.name, manoeuvre, s, *res))
    return eps


# --- outputs -----------------------------------------------------------------------------------
def episodes_csv(episodes: Iterable[Episode]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for e in episodes:
        w.writerow([e.level, e.manoeuvre, e.seed, int(e.success), repr(e.terminal_reward),
                    e.end_reason, e.steps])
    return buf.getvalue()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def out_dir(model: str) -> str:
    """The folder of a run that holds the ladder flown by `model` (model.zip or best_model.zip)."""
    return OUT_DIR + "_best" if model == runs.BEST_MODEL else OUT_DIR


def write_outputs(run: str | os.PathLike[str], result: dict[str, Any],
                  episodes: Sequence[Episode]) -> Path:
    """RUN/robustness/{robustness.json, robustness.csv, robustness.png} (RUN/robustness_best/ for
    best_model.zip), each written to a temp name and renamed once all three are ready."""
    from ..plots.robustness_plots import plot_ladder

    name = result.get("model", runs.MODEL)
    folder = Path(run) / out_dir(name)
    first, last = result["seeds"]
    model = "" if name == runs.MODEL else f" ({name})"
    png = plot_ladder(result, episodes, title=f"{result['run']}{model}: {result['episodes']} "
                      f"seeded episodes per level (seeds {first}–{last}), deterministic policy")
    contents = {"robustness.json": (json.dumps(result, indent=2, sort_keys=True) + "\n").encode(),
                "robustness.csv": episodes_csv(episodes).encode(), "robustness.png": png}
    folder.mkdir(exist_ok=True)
    mode = 0o666 & ~_umask()
    temps: dict[str, str] = {}
    try:
        for name, data in contents.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", dir=folder)
            temps[name] = tmp
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(tmp, mode)  # mkstemp makes 0600; the outputs are ordinary files
        for name, tmp in temps.items():
            os.replace(tmp, folder / name)
    finally:
        for tmp in temps.values():
            Path(tmp).unlink(missing_ok=True)
    return folder


def bar_misses(result: dict[str, Any], bar: dict[str, float] = ROBUST_BAR
               ) -> dict[str, list[str]]:
    """Per manoeuvre, the levels of `bar` where the run's success rate falls short, as
    "name 76% < 80%" (empty: the run meets the bar). A level of `bar` the result lacks is a
    LadderError: a bar is judged on the levels it names, flown."""
    levels = {lv["name"]: lv for lv in result["levels"]}
    missing = [name for name in bar if name not in levels]
    if missing:
        raise LadderError(f"the result has no level {missing[0]!r}; fly a ladder that has "
                          f"{', '.join(map(repr, bar))} (--ladder outdoor or default)")
    out: dict[str, list[str]] = {}
    for m in result["manoeuvres"]:
        out[m] = [f"{name} {levels[name]['manoeuvres'][m]['success_rate']:.0%} < {least:.0%}"
                  for name, least in bar.items()
                  if levels[name]["manoeuvres"][m]["success_rate"] < least]
    return out


def format_table(result: dict[str, Any]) -> str:
    """A plain-text table of the result, one line per level and manoeuvre."""
    width = max(len(lv["name"]) for lv in result["levels"]) + 2
    multi = len(result["manoeuvres"]) > 1
    head = f"{'level':{width}}" + (f"{'manoeuvre':12}" if multi else "")
    lines = [head + f"{'success':>8}  {'terminal reward median [q1, q3]':34}end reasons"]
    for lv in result["levels"]:
        for m, s in lv["manoeuvres"].items():
            r = s["terminal_reward"]
            reasons = ", ".join(f"{k} {v}" for k, v in s["end_reasons"].items())
            spread = f"{r['median']:9.2f} [{r['q1']:.2f}, {r['q3']:.2f}]"
            lines.append(f"{lv['name']:{width}}" + (f"{m:12}" if multi else "")
                         + f"{s['success_rate']:8.0%}  {spread:34}{reasons}")
    return "\n".join(lines)
