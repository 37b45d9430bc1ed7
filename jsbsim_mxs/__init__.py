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

__version__ = "0.1.0"

import sys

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

MANOEUVRE_IDS = {"descent": "Descent", "hover": "Hover", "turnaround": "Turnaround",
                 "climb": "Climb"}

__all__ = [
    "Manoeuvre", "ManoeuvreError", "Outcome", "StepState", "__version__", "make_manoeuvre",
    "manoeuvre_class", "manoeuvre_params", "param", "register_manoeuvre",
    "registered_manoeuvres",
]


def _register() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # the generator and reference model work without Gymnasium
        return
    entry = "jsbsim_mxs.envs.env:MXSEnv"
    if "jsbsim_mxs/MXS-v0" not in registry:
        register(id="jsbsim_mxs/MXS-v0", entry_point=entry)
    if "jsbsim_mxs/MXS6-v0" not in registry:
        register(id="jsbsim_mxs/MXS6-v0", entry_point="jsbsim_mxs.envs.env6:MXS6Env")
    for manoeuvre, label in MANOEUVRE_IDS.items():
        env_id = f"jsbsim_mxs/{label}-v0"
        if env_id not in registry:
            register(id=env_id, entry_point=entry, kwargs={"manoeuvre": manoeuvre})
    from .training.config import PRESETS, load_preset_env, preset_env_id

    for name in PRESETS:
        env_id = preset_env_id(name)
        if env_id not in registry:
            cfg = load_preset_env(name)
            kwargs = cfg.env_kwargs()
            # The preset's env (MXS-v0, or MXS6-v0 for six_dof) with its settings as kwargs.
            register(id=env_id, entry_point=registry[cfg.env_id()].entry_point, kwargs=kwargs)


_register()

# SB3 model zips trained before the package was grouped by stage (a run with
# train.lr_schedule = "linear") pickle the class `jsbsim_mxs.algorithms.LinearSchedule` by name;
# this alias lets them unpickle. The module is loaded anyway (config needs it), without torch.
from .training import algorithms as _algorithms  # noqa: E402

sys.modules.setdefault("jsbsim_mxs.algorithms", _algorithms)
