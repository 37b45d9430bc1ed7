"""jsbsim-mxs: the FMS MXS2 wind-tunnel model as a JSBSim aircraft, with Gymnasium manoeuvres.

Importing the package registers the environments `jsbsim_mxs/MXS-v0` and (6-DoF)
`jsbsim_mxs/MXS6-v0` with Gymnasium.
"""

__version__ = "0.1.0"


def _register() -> None:
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:  # the generator and reference model work without Gymnasium
        return
    if "jsbsim_mxs/MXS-v0" not in registry:
        register(id="jsbsim_mxs/MXS-v0", entry_point="jsbsim_mxs.env:MXSEnv")
    if "jsbsim_mxs/MXS6-v0" not in registry:
        register(id="jsbsim_mxs/MXS6-v0", entry_point="jsbsim_mxs.env6:MXS6Env")


_register()
