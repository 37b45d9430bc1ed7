"""The environment refuses what it cannot honour, and behaves as a Gymnasium user expects."""

from __future__ import annotations

import itertools
import math
import pickle

import numpy as np
import pytest

from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.flight.sim import Simulator, Start

OK = np.array([0.0, 0.25], np.float32)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"manoeuvres": ["hover", "hover"]}, "distinct"),
    ({"manoeuvres": []}, "non-empty"),
    ({"manoeuvres": "hover"}, "must be a list of manoeuvre names"),
    ({"reduced_observation": "no"}, "reduced_observation must be true or false"),
    ({"air_data": 1}, "air_data must be true or false"),
    ({"max_steps": 1.7}, "max_steps must be an integer"),
    ({"max_steps": 0}, "max_steps must be an integer >= 1"),
    ({"airspeed_noise": 100.0}, "must stay within 10..25"),
    ({"airspeed_noise": -1.0}, "airspeed_noise must be a number >= 0"),
    ({"alpha_noise": float("nan")}, "alpha_noise must be a number in 0..0.5"),
    ({"gamma_noise": 2.0}, "gamma_noise must be a number in 0..0.5"),
    ({"airspeed": 16.0}, "no published trim at 16"),
    ({"airspeed": True}, "airspeed must be a real number"),
    ({"start": "wherever"}, "start must be"),
    ({"manoeuvre": "loop"}, "unknown manoeuvre 'loop'"),
])
def test_constructor_is_strict(kwargs, message):
    args = {"manoeuvre": "descent", **kwargs}
    with pytest.raises(ValueError, match=message) as e:
        MXSEnv(**args)
    assert "\n" not in str(e.value)


def test_unknown_keyword_is_a_type_error():
    with pytest.raises(TypeError, match="unknown parameter 'x_limit'"):
        MXSEnv("descent", x_limit=3)


@pytest.mark.parametrize(("options", "message"), [
    ("hover", "reset options must be a dict"),
    ({"sate": {}}, "unknown reset option 'sate'"),
    ({"manoeuvre": "climb"}, "is not one of"),
    ({"state": {"u": 65.0, "w": 0.0, "theta": 0.0}}, "airspeed 65 m/s above 60"),
    ({"state": {"u": 15.0, "w": 0.0, "theta": 0.0, "elevator": 0.6}}, "elevator 0.6"),
    ({"state": {"u": 15.0, "w": 0.0, "theta": 0.0, "throttle": 1.2}}, "throttle 1.2"),
    ({"state": {"u": 15.0, "w": 0.0, "theta": 0.0, "q": 80.0}}, "q 80"),
    ({"state": {"u": 15.0, "w": float("inf"), "theta": 0.0}}, "must be finite"),
    ({"state": {"u": 15.0, "theta": 0.0}}, "needs u, w, theta"),
])
def test_reset_options_are_checked(options, message):
    env = MXSEnv("descent")
    with pytest.raises(ValueError, match=message):
        env.reset(options=options)


def test_step_after_the_end_raises_until_reset():
    env = MXSEnv("climb", reduced_observation=True, max_steps=3)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(OK)
    env.reset(seed=0)
    for _ in range(3):
        *_, truncated, _ = env.step(OK)
    assert truncated
    with pytest.raises(RuntimeError, match="has ended"):
        env.step(OK)
    env.reset()
    env.step(OK)  # fine again


@pytest.mark.parametrize("action", [
    np.array([0.0, 0.5], np.complex64), np.array([0.0, 1.0], bool), np.array(["0", "1"]),
    np.array([0.0, 0.5], object), np.array([[0.0, 0.5]], np.float32), [True, False],
    ["0.1", "0.5"], [0.1], (0.1, 0.2, 0.3), 0.5, None,
])
def test_actions_must_be_two_real_numbers(action):
    env = MXSEnv("descent")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="2 real numbers"):
        env.step(action)


def test_lists_and_integer_arrays_are_fine():
    env = MXSEnv("descent")
    env.reset(seed=0)
    env.step([0, 1])
    env.step(np.array([0, 1], np.int64))
    env.step((0.1, np.float64(0.4)))


def test_pickle_rebuilds_from_constructor_arguments():
    env = MXSEnv("descent", reduced_observation=True, x_lim=40.0, airspeed_noise=1.0)
    copy = pickle.loads(pickle.dumps(env))
    assert copy.observation_space == env.observation_space and copy.dt == 0.01
    a, _ = env.reset(seed=5)
    b, _ = copy.reset(seed=5)
    np.testing.assert_array_equal(a, b)
    assert copy.rewards["descent"].x_lim == 40.0


def test_elevator_commands_through_the_flight_control_system():
    sim = Simulator()
    sim.reset(Start(15.0, 0.5, 0.03, elevator=0.1, throttle=0.3))
    f = sim.fdm
    assert f["fcs/mxs/elevator-rad"] == 0.1 and f["fcs/mxs/throttle-norm"] == 0.3
    # JSBSim's own command adds in with JSBSim's sign: +1 = 30 deg trailing edge down.
    f["fcs/elevator-cmd-norm"] = 0.5
    sim.step()
    assert f["fcs/mxs/elevator-rad"] == pytest.approx(0.1 - 0.5 * math.radians(30.0))
    f["fcs/elevator-cmd-norm"] = 0.0


def test_optional_servo_lags_and_rate_limits():
    sim = Simulator()
    sim.reset(Start(15.0, 0.5, 0.03, elevator=0.0, throttle=0.3))
    sim.set_actuator(True)
    sim.set_controls(0.5, 0.3)  # a 0.5 rad step
    positions = []
    for _ in range(10):
        sim.step()
        positions.append(sim.fdm["fcs/mxs/elevator-rad"])
    rate = math.radians(600.0)
    # Rate-limited at first (600 deg/s = 0.105 rad per 0.01 s step), lagging behind the command.
    assert 0.0 < positions[0] <= rate * 0.01 + 1e-12
    assert all(b - a <= rate * 0.01 + 1e-12 for a, b in itertools.pairwise(positions))
    assert 0.3 < positions[-1] < 0.5
    sim.set_actuator(False)
    sim.step()
    assert sim.fdm["fcs/mxs/elevator-rad"] == 0.5
