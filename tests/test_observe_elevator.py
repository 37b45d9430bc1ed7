"""The `observe_elevator` observation: the elevator deflection the rate actions integrate.

Checked against what it claims: the element is the start's deflection plus the sum of the
rate actions (within +-60 deg/s) x 0.01 s, held within +-30 deg, delayed with the actions under
latency, free of sensor errors; and every other element, the flight and the rewards are exactly
as without it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jsbsim_mxs.envs.env import MAX_ELEVATOR, MAX_RATE, MXSEnv
from jsbsim_mxs.envs.env6 import MXS6Env

DT = 0.01
RATES = [float(np.float32(0.9 * math.sin(0.07 * k) + 0.3)) for k in range(200)]


def _fly(env, actions):
    obs, info = env.reset(seed=4)
    out = [(obs, 0.0, info)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("latency", [0, 3])
def test_it_is_the_integral_of_the_rate_actions(latency: int) -> None:
    env = MXSEnv("hover", observe_elevator=True, latency=latency, sensor_noise=1.0,
                 sensor_bias=1.0)
    assert env.observation_names[-1] == "elevator"
    assert env.observation_space.high[-1] == pytest.approx(math.radians(30))
    flown = _fly(env, [np.array([r, 0.8], np.float32) for r in RATES])
    assert len(flown) > 100
    expect = flown[0][2]["elevator"]  # the published trim's deflection
    assert flown[0][0][-1] == pytest.approx(expect, abs=1e-7)  # no noise, no bias
    for k, (obs, _, info) in enumerate(flown[1:]):
        if k >= latency:  # the rate chosen `latency` steps ago moves it now
            rate = min(max(RATES[k - latency], -MAX_RATE), MAX_RATE)  # the action box
            expect = min(max(expect + rate * DT, -MAX_ELEVATOR), MAX_ELEVATOR)
        assert obs[-1] == pytest.approx(expect, abs=1e-6)
        assert info["elevator"] == pytest.approx(expect, abs=1e-12)


def test_it_is_held_at_the_stop() -> None:
    env = MXSEnv("descent", observe_elevator=True)
    flown = _fly(env, [np.array([1.0, 0.5], np.float32)] * 80)
    assert flown[-1][0][-1] == pytest.approx(MAX_ELEVATOR, abs=1e-6)


@pytest.mark.parametrize("kwargs", [{"manoeuvre": "hover", "air_data": True},
                                    {"manoeuvre": "descent", "reduced_observation": True},
                                    {"manoeuvre": None, "manoeuvres": ["hover", "descent"]}])
def test_nothing_else_changes(kwargs) -> None:
    plain, seen = MXSEnv(**kwargs), MXSEnv(observe_elevator=True, **kwargs)
    at = seen.observation_names.index("elevator")
    assert seen.observation_names[:at] + seen.observation_names[at + 1:] == \
        plain.observation_names
    actions = [np.array([r, 0.7], np.float32) for r in RATES]
    for (a, ra, ia), (b, rb, ib) in zip(_fly(plain, actions), _fly(seen, actions), strict=True):
        np.testing.assert_array_equal(np.delete(b, at), a)
        assert ra == rb and ia["pitch"] == ib["pitch"]


def test_six_dof() -> None:
    env = MXS6Env("roll", observe_elevator=True, air_data=True)
    assert env.observation_names[-4:] == ("airspeed", "alpha", "beta", "elevator")
    flown = _fly(env, [np.array([0.5, 0.8, 0.1, -0.1], np.float32)] * 30)
    for obs, _, info in flown:
        assert obs[-1] == pytest.approx(info["elevator"], abs=1e-7)
    assert flown[-1][0][-1] == pytest.approx(flown[0][2]["elevator"] + 30 * 0.5 * DT, abs=1e-6)
