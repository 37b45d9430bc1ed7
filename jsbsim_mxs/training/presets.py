"""Config files and the shipped presets: reading a TOML config (on top of its `base`, if it names
one), the presets A-G and our own, and the ids and files derived from them."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from .runconfig import RunConfig, _parse_toml, _read, _resolve
from .schema import _SCHEMA, ALGO_TABLES, ConfigError

PUBLISHED_PRESETS = ("A", "B", "C", "D", "E", "F", "G")
# Every TOML file in presets/ is a preset: the published runs and our own (e.g. A-wind).
# The presets are the data package jsbsim_mxs/presets/, beside this stage's folder.
PRESET_DIR = Path(__file__).resolve().parent.parent / "presets"
PRESETS = tuple(sorted(p.stem for p in PRESET_DIR.glob("*.toml")))
# Published run -> (the preset that learns it in most seeds, the model file that is its
# controller: model.zip, or best_model.zip for the best evaluation during training);
# docs/RESULTS.md, "Recipes".
RECIPES = {"A": ("A-recipe", "best_model.zip"), "B": ("B-fast", "best_model.zip"),
           "C": ("C-fast", "best_model.zip"), "D": ("D-fast", "model.zip"),
           "E": ("E-recipe", "best_model.zip"), "F": ("F-fast", "best_model.zip"),
           "G": ("G-fast", "best_model.zip")}


def load_config(path: str | os.PathLike[str], *, where: str | None = None) -> RunConfig:
    """Read and validate a run config file; ``where`` names it in errors (default: the path).
    A top-level ``base`` (a preset's name, or a config file relative to this one) is resolved
    first and the file's keys are set on top of it, as ``--set`` would set them."""
    where = str(path) if where is None else where
    return _load(Path(path), where, chain=())


def _load(path: Path, where: str, *, chain: tuple[Path, ...], trim: bool = False) -> RunConfig:
    """`path` resolved on top of its ``base`` (if any; ``chain`` holds the files that led here);
    ``trim`` drops the SB3 keywords beyond the schema, in the file and its bases."""
    raw = _parse_toml(_read(path, where), where)
    if trim:
        for table in (*ALGO_TABLES.values(), "policy"):
            if isinstance(raw.get(table), dict):
                raw[table] = {k: v for k, v in raw[table].items() if k in _SCHEMA.get(table, {})}
    base = None
    if "base" in raw:
        base = _base(raw.pop("base"), path, where, (*chain, path.resolve()), trim)
    return _resolve(raw, where, base, where, path.resolve().parent)


def _base(name: Any, path: Path, where: str, chain: tuple[Path, ...], trim: bool) -> RunConfig:
    """The config named by ``base`` in `path`: a shipped preset, or a .toml file beside it."""
    if not isinstance(name, str) or not name:
        raise ConfigError(f"{where}: base must be a preset name or a .toml file, got {name!r}")
    try:
        if name.endswith(".toml"):
            target = (path.resolve().parent / name).resolve()
            label = str(target)
        else:
            target, label = preset_path(name), f"preset {_preset_name(name)}"
        if target.resolve() in chain:
            raise ConfigError("leads back to itself")
        return _load(target, label, chain=chain, trim=trim)
    except ConfigError as exc:
        raise ConfigError(f"{where}: base {name!r}: {exc}") from None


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
    return _load(path, where, chain=(), trim=True)


def preset_env_id(name: str) -> str:
    """The Gymnasium id registered for preset `name`: its env settings as the id's kwargs."""
    label = _preset_name(name)
    return f"jsbsim_mxs/Run{label[:1].upper()}{label[1:]}-v0"  # RunA-v0, RunA-wind-v0, RunRoll-v0


ENV_IDS_FILE = PRESET_DIR / "env_ids.json"


def env_ids_json() -> str:
    """The presets' Gymnasium ids with their env and kwargs, as JSON: importing the package
    registers them from this file, so it needs none of the training code that resolves them."""
    ids = {}
    for name in PRESETS:
        cfg = load_preset_env(name)
        ids[preset_env_id(name)] = {"env": cfg.env_id(), "kwargs": _tagged(cfg.env_kwargs())}
    return json.dumps(ids, indent=1) + "\n"


def _tagged(value: Any) -> Any:
    """`value` for JSON with its tuples kept apart from its lists: a tuple is {"tuple": [...]}
    (the config resolves waypoints to tuples and keeps some ranges as lists)."""
    if isinstance(value, tuple):
        return {"tuple": [_tagged(v) for v in value]}
    if isinstance(value, list):
        return [_tagged(v) for v in value]
    if isinstance(value, dict):
        return {k: _tagged(v) for k, v in value.items()}
    return value
