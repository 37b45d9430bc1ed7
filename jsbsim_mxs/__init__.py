"""jsbsim-mxs: the FMS MXS2 wind-tunnel model as a JSBSim aircraft, with Gymnasium manoeuvres.

Importing the package registers the environment `jsbsim_mxs/MXS-v0` with Gymnasium and the four
published manoeuvres with the manoeuvre API (`jsbsim_mxs.manoeuvres`, docs/MANOEUVRE-API.md).
"""

__version__ = "0.1.0"

from . import rewards  # noqa: F401 - registers the published four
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
    if "jsbsim_mxs/MXS-v0" not in registry:
        register(id="jsbsim_mxs/MXS-v0", entry_point="jsbsim_mxs.env:MXSEnv")


_register()
