"""jsbsim-mxs: the FMS MXS2 wind-tunnel model as a JSBSim aircraft, with Gymnasium manoeuvres.

Importing the package registers with Gymnasium:

- `jsbsim_mxs/MXS-v0`: the environment; every setting a keyword argument.
- `jsbsim_mxs/Descent-v0`, `Hover-v0`, `Turnaround-v0`, `Climb-v0`: one manoeuvre each, with the
  defaults (full observation, published start).
- `jsbsim_mxs/RunA-v0` ... `RunG-v0`: the paper's runs, the preset's env settings as the id's
  kwargs, so tools that make envs from an id alone (rl-zoo3's evaluation env) get the right
  spaces.
- `jsbsim_mxs/MXS6-v0`: the six-degree-of-freedom environment (docs/LATERAL.md).

None has a `max_episode_steps` (a TimeLimit): the env ends its own episodes at its `max_steps`
(1000 = 10 s unless set), so `gym.make(id, max_steps=2000)` flies 2000 steps.

It also registers the four published manoeuvres and the 6-DoF `roll` with the manoeuvre API
(`jsbsim_mxs.manoeuvres`, docs/MANOEUVRE-API.md).
"""

import json
from importlib.resources import files
from typing import Any

from .envs import (
    rewards,  # noqa: F401 - registers the published four
    rewards_lateral,  # noqa: F401 - registers roll (6-DoF)
)
from .manoeuvres import (
    Manoeuvre,
    ManoeuvreError,
    Outcome,
    StepState,
    make_manoeuvre,
    manoeuvre_class,
    manoeuvre_params,
    param,
    register_manoeuvre,
    registered_manoeuvres,
)
from .version import __version__

MANOEUVRE_IDS = {"descent": "Descent", "hover": "Hover", "turnaround": "Turnaround",
                 "climb": "Climb"}

__all__ = [
    "Manoeuvre", "ManoeuvreError", "Outcome", "StepState", "__version__", "make_manoeuvre",
    "manoeuvre_class", "manoeuvre_params", "param", "register_manoeuvre",
    "registered_manoeuvres",
]


try:
    from gymnasium.envs.registration import register as _gym_register
    from gymnasium.envs.registration import registry as _registry
except ImportError:  # the generator and reference model work without Gymnasium
    _gym_register = _registry = None


def _register() -> None:
    if _gym_register is None:
        return
    entry = "jsbsim_mxs.envs.env:MXSEnv"
    if "jsbsim_mxs/MXS-v0" not in _registry:
        _gym_register(id="jsbsim_mxs/MXS-v0", entry_point=entry)
    if "jsbsim_mxs/MXS6-v0" not in _registry:
        _gym_register(id="jsbsim_mxs/MXS6-v0", entry_point="jsbsim_mxs.envs.env6:MXS6Env")
    for manoeuvre, label in MANOEUVRE_IDS.items():
        env_id = f"jsbsim_mxs/{label}-v0"
        if env_id not in _registry:
            _gym_register(id=env_id, entry_point=entry, kwargs={"manoeuvre": manoeuvre})
    # The presets' ids come from a file derived from the presets (tools/preset_files.py keeps it
    # current, tests/test_zoo.py checks it), so registering them runs no training code.
    ids = json.loads(files("jsbsim_mxs.presets").joinpath("env_ids.json").read_text("utf-8"),
                     object_hook=_untag)
    for env_id, spec in ids.items():
        if env_id not in _registry:
            # The preset's env (MXS-v0, or MXS6-v0 for six_dof) with its settings as kwargs.
            _gym_register(id=env_id, entry_point=_registry[spec["env"]].entry_point,
                          kwargs=spec["kwargs"])


def _untag(obj: dict[str, Any]) -> Any:
    """env_ids.json writes a tuple as {"tuple": [...]}, so the kwargs come back as the config
    resolves them (waypoints as tuples, ranges as lists)."""
    return tuple(obj["tuple"]) if set(obj) == {"tuple"} else obj


_register()
