"""Run configurations: one declarative TOML file per training run (in the style of rl-zoo3).

The public face of the configs, split by what each part holds:

- `jsbsim_mxs.training.schema`: every table and key with its default and its check (the file
  format is documented there);
- `jsbsim_mxs.training.runconfig`: `RunConfig`, resolving a file's keys on the schema or on a
  base config, writing it back as TOML, describing a change;
- `jsbsim_mxs.training.presets`: reading config files (on top of a `base`, if one is named), the
  shipped presets, their Gymnasium ids and the registered-ids file;
- `jsbsim_mxs.training.waypoints`: waypoint files;
- `jsbsim_mxs.training.zoo`: rl-zoo3's hyperparameter file.

Every name below stays importable from here, as it was before the split.
"""

from __future__ import annotations

from .presets import (
    ENV_IDS_FILE,
    PRESET_DIR,
    PRESETS,
    PUBLISHED_PRESETS,
    RECIPES,
    env_ids_json,
    load_config,
    load_preset,
    load_preset_env,
    preset_env_id,
    preset_path,
)
from .runconfig import RunConfig, _toml, describe_changes
from .schema import (
    _SCHEMA,
    ALGO_TABLES,
    MANOEUVRE_KEYS,
    MAX_TIMESTEPS,
    PUBLISHED_AIRSPEEDS,
    ConfigError,
)
from .waypoints import load_waypoints
from .zoo import RL_ZOO3_FILE, rl_zoo3_unsupported, rl_zoo3_yaml

__all__ = [
    "ALGO_TABLES", "ENV_IDS_FILE", "MANOEUVRE_KEYS", "MAX_TIMESTEPS", "PRESETS", "PRESET_DIR",
    "PUBLISHED_AIRSPEEDS", "PUBLISHED_PRESETS", "RECIPES", "RL_ZOO3_FILE", "_SCHEMA",
    "ConfigError", "RunConfig", "_toml", "describe_changes", "env_ids_json", "load_config",
    "load_preset", "load_preset_env", "load_waypoints", "preset_env_id", "preset_path",
    "rl_zoo3_unsupported", "rl_zoo3_yaml",
]
