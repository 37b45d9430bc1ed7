"""The `wind_estimate` observation: the wind a flight computer estimates from its sensors.

Checked against the equations it claims (jsbsim_mxs.envs.env.MXSEnv._estimate_wind): without
sensor errors it is the steady wind JSBSim flies, at every step; with them it is exactly the
stated low-pass of the instantaneous estimate computed from the sensed elements of the same
observation; and it changes nothing else the env observes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.envs.env6 import MXS6Env

ACTIONS = [np.array([0.4 * math.sin(0.05 * k), 0.9], np.float32) for k in range(150)]


def _instant(obs: np.ndarray, names: tuple[str, ...]) -> tuple[float, float]:
    """The wind of one observation, written out independently of the env's code."""
    g = {n: float(obs[names.index(n)]) for n in ("u", "w", "qj", "qw", "airspeed", "alpha")}
    theta = 2 * math.atan2(g["qj"], g["qw"])
    bu = g["u"] - g["airspeed"] * math.cos(g["alpha"])
    bw = g["w"] - g["airspeed"] * math.sin(g["alpha"])
    return (bu * math.cos(theta) + bw * math.sin(theta),
            -bu * math.sin(theta) + bw * math.cos(theta))


def test_without_sensor_errors_it_is_the_steady_wind_at_every_step() -> None:
    env = MXSEnv("hover", air_data=True, wind_estimate=0.25,
                 wind={"steady": {"north": -2.5, "down": 0.8}})
    obs, _ = env.reset(seed=0)
    seen = [obs[-2:]]
    for a in ACTIONS[:100]:
        obs, _, term, trunc, info = env.step(a)
        assert info["wind"] == pytest.approx((-2.5, 0.8), abs=1e-9)
        seen.append(obs[-2:])
        if term or trunc:
            break
    # float32 velocities of up to 15 m/s are subtracted: a few 1e-6 of error, no lag.
    np.testing.assert_allclose(np.array(seen), [[-2.5, 0.8]] * len(seen), atol=2e-5)


def test_with_sensor_errors_it_is_the_stated_low_pass_of_the_sensed_values() -> None:
    tau = 0.3
    env = MXSEnv("descent", air_data=True, wind_estimate=tau, sensor_noise=1.0,
                 sensor_bias=1.0, wind={"steady": {"north": 2.0}})
    names = env.observation_names
    k = 1 - math.exp(-0.01 / tau)
    obs, _ = env.reset(seed=3)
    est = _instant(obs, names)
    assert obs[-2:] == pytest.approx(est, abs=1e-5)  # started at the first value
    errors = []
    for a in ACTIONS:
        obs, _, term, trunc, _ = env.step(a)
        n, d = _instant(obs, names)
        est = (est[0] + k * (n - est[0]), est[1] + k * (d - est[1]))
        assert obs[-2:] == pytest.approx(est, abs=1e-5)
        errors.append((n - 2.0, obs[-2] - 2.0))
        if term or trunc:
            break
    raw, filtered = np.array(errors).T
    # The pitot's 0.5 m/s of noise: the low-pass leaves a small fraction of it.
    assert raw.std() > 0.3 and filtered.std() < 0.5 * raw.std()


def test_it_only_appends() -> None:
    plain = MXSEnv("climb", air_data=True, reduced_observation=True)
    est = MXSEnv("climb", air_data=True, reduced_observation=True, wind_estimate=1.0)
    assert est.observation_names == (*plain.observation_names, "wind_north", "wind_down")
    a, _ = plain.reset(seed=5)
    b, _ = est.reset(seed=5)
    for act in ACTIONS[:40]:
        np.testing.assert_array_equal(a, b[:-2])
        a = plain.step(act)[0]
        b = est.step(act)[0]
    assert est.observation_space.shape == (len(est.observation_names),)


@pytest.mark.parametrize("kwargs, message", [
    ({"wind_estimate": 0.25}, "needs air_data"),
    ({"air_data": True, "wind_estimate": -1.0}, r"wind_estimate must be a number in 0\.\.10"),
    ({"air_data": True, "wind_estimate": True}, "wind_estimate must be"),
])
def test_bad_values_are_refused(kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        MXSEnv("hover", **kwargs)


def test_the_6dof_env_refuses_it() -> None:
    with pytest.raises(ValueError, match="MXS-v0"):
        MXS6Env("roll", air_data=True, wind_estimate=0.25)
