"""`jsbsim_mxs/MXS-v0` through Gymnasium and SB3: API checks, controls, ends, starts, vectorisation.

Everything here goes through the environment (JSBSim); rewards are recomputed by hand from the
returned observations only to check the environment's terminal values against docs/MANOEUVRES.md.
"""

from __future__ import annotations

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest

import jsbsim_mxs  # noqa: F401  (registers jsbsim_mxs/MXS-v0)
from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.aero.model import ReferenceModel, published_start
from jsbsim_mxs.envs.env import MXSEnv

ENV_ID = "jsbsim_mxs/MXS-v0"
FITS = load_fits()
TRIM15 = FITS.published_trim(15.0)
ETA0 = math.radians(-3.8954256604237965)  # published 15 m/s trim elevator (MODEL.md)
TAU0 = 0.24329511510533755  # published 15 m/s trim throttle
ALPHA0 = math.radians(2.0575192094723063)
MAX_RATE = math.radians(60.0)
MAX_ELEV = math.radians(30.0)
# 13-state indices
X, Z, U, W, QJ, QW, Q = 0, 2, 3, 5, 7, 9, 11

# Run B's settings (docs/MANOEUVRES.md, runs A–G).
WAYPOINTS = {"x_lim": 45.0, "w_wp": 0.15, "waypoints": [(10.0, -2.0), (30.0, 5.0)]}
MULTI = {"manoeuvres": ["hover", "descent"], "reduced_observation": True,
         "airspeed_noise": 1.0, "gamma_noise": 0.2}

# The only warning gymnasium's checker may give. The published action box
# [-60°/s, 0]..[+60°/s, 1] is prescribed by the product spec (MODEL.md, "Controls as the
# published agents drove them"), so this recommendation cannot be followed; any other warning
# is a failure.
ALLOWED_WARNING = "For Box action spaces, we recommend using a symmetric and normalized space"


def make(**kwargs):
    return gym.make(ENV_ID, **kwargs)


def trim_action(throttle: float = TAU0) -> np.ndarray:
    return np.array([0.0, throttle], dtype=np.float32)


def run_until_end(env, action, limit=1000):
    """Step `action` until terminated or truncated; returns (obs list, last step tuple)."""
    observations = []
    for _ in range(limit):
        out = env.step(action)
        observations.append(out[0])
        if out[2] or out[3]:
            return observations, out
    raise AssertionError(f"episode did not end within {limit} steps")


# ------------------------------------------------------------------ API checkers


CHECK_CONFIGS = {
    "descent": {"manoeuvre": "descent"},
    "descent_waypoints": {"manoeuvre": "descent", **WAYPOINTS},
    "hover": {"manoeuvre": "hover"},
    "turnaround": {"manoeuvre": "turnaround"},
    "climb": {"manoeuvre": "climb"},
    "descent_reduced": {"manoeuvre": "descent", "reduced_observation": True},
    "climb_reduced": {"manoeuvre": "climb", "reduced_observation": True},
    "multi_noise": MULTI,
    "multi_full_obs": {"manoeuvres": ["hover", "descent"], "airspeed_noise": 1.0,
                       "gamma_noise": 0.2},
    "trim_start": {"start": "trim"},
    "ansi": {"render_mode": "ansi"},
    "rgb_array": {"render_mode": "rgb_array"},
}


@pytest.mark.parametrize("name", list(CHECK_CONFIGS))
def test_gymnasium_check_env_passes_with_only_the_action_box_warning(name):
    from gymnasium.utils.env_checker import check_env

    old_level = gym.logger.min_level
    gym.logger.min_level = gym.logger.WARN  # gymnasium's logger warns through warnings.warn
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            env = make(**CHECK_CONFIGS[name])
            check_env(env.unwrapped)
            env.close()
    finally:
        gym.logger.min_level = old_level
    others = [f"{w.category.__name__}: {w.message}" for w in caught
              if ALLOWED_WARNING not in str(w.message)]
    assert others == [], f"unexpected warnings from check_env on {name}: {others}"


def test_sb3_check_env_passes():
    from stable_baselines3.common.env_checker import check_env

    for cfg in ({}, MULTI):
        env = make(**cfg)
        check_env(env.unwrapped, warn=False)
        env.close()


# ------------------------------------------------------------------ spaces


def test_action_space_is_the_published_box():
    env = make()
    space = env.action_space
    assert isinstance(space, gym.spaces.Box)
    assert space.dtype == np.float32
    assert space.shape == (2,)
    np.testing.assert_array_equal(space.low, np.array([-MAX_RATE, 0.0], np.float32))
    np.testing.assert_array_equal(space.high, np.array([MAX_RATE, 1.0], np.float32))


@pytest.mark.parametrize(("cfg", "n"), [
    ({}, 13),
    ({"reduced_observation": True}, 7),
    ({"manoeuvres": ["hover", "descent"], "reduced_observation": True}, 9),
    ({"manoeuvres": ["hover", "descent"]}, 15),
])
def test_observation_space_shape_and_dtype(cfg, n):
    env = make(**cfg)
    assert env.observation_space.shape == (n,)
    assert env.observation_space.dtype == np.float32
    obs, _ = env.reset(seed=0)
    assert obs.shape == (n,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(trim_action())
    assert obs.shape == (n,) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)


# ------------------------------------------------------------------ controls (MODEL.md)


def test_controls_rate_integrates_and_throttle_is_set():
    env = make(manoeuvre="hover")
    _, info = env.reset(seed=0)
    assert info["elevator"] == pytest.approx(ETA0, abs=1e-12)
    assert info["throttle"] == pytest.approx(TAU0, abs=1e-12)
    _, _, term, trunc, info = env.step(np.array([1.0, 0.7], np.float32))
    assert not (term or trunc)
    assert info["elevator"] == pytest.approx(ETA0 + 1.0 * 0.01, abs=1e-12)
    assert info["throttle"] == float(np.float32(0.7))


def test_controls_elevator_saturates_at_30_degrees():
    env = make(manoeuvre="hover")
    env.reset(seed=0)
    rate = env.action_space.high[0]
    elevators = []
    for _ in range(60):
        _, _, term, trunc, info = env.step(np.array([rate, TAU0], np.float32))
        assert not (term or trunc)
        elevators.append(info["elevator"])
    assert np.all(np.diff(elevators) >= 0)
    # (30 + 3.9)° at 0.6°/step saturates after 57 steps; from then on exactly at the limit.
    assert elevators[-1] == math.radians(30.0)
    assert elevators[56] == math.radians(30.0) and elevators[55] < math.radians(30.0)
    # and back down: full negative rate saturates at exactly -30°.
    for _ in range(110):
        _, _, _, _, info = env.step(np.array([-rate, TAU0], np.float32))
    assert info["elevator"] == -math.radians(30.0)


def test_out_of_box_actions_are_clipped():
    env = make(manoeuvre="hover")
    _, info = env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([5.0, 1.5], np.float32))
    assert info["elevator"] == pytest.approx(ETA0 + MAX_RATE * 0.01, abs=1e-12)
    assert info["throttle"] == 1.0
    e1 = info["elevator"]
    _, _, _, _, info = env.step(np.array([-5.0, -0.5], np.float32))
    assert info["elevator"] == pytest.approx(e1 - MAX_RATE * 0.01, abs=1e-12)
    assert info["throttle"] == 0.0


@pytest.mark.parametrize("bad", [[math.nan, 0.5], [0.0, math.inf], [-math.inf, 0.2],
                                 [math.nan, math.nan]])
def test_non_finite_action_raises(bad):
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(np.array(bad, np.float32))
    # the env is still usable
    obs, *_ = env.step(trim_action())
    assert np.isfinite(obs).all()


# ------------------------------------------------------------------ determinism


def fly(env, seed, actions):
    """reset(seed), then the action sequence, resetting (unseeded) whenever an episode ends."""
    obs, _ = env.reset(seed=seed)
    out_obs, out_rew, out_flags = [obs], [], []
    for a in actions:
        obs, r, term, trunc, _ = env.step(a)
        out_obs.append(obs)
        out_rew.append(r)
        out_flags.append((term, trunc))
        if term or trunc:
            obs, _ = env.reset()
            out_obs.append(obs)
    return np.array(out_obs), np.array(out_rew), out_flags


def random_actions(seed, n):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-MAX_RATE, MAX_RATE, n),
                            rng.uniform(0.0, 1.0, n)]).astype(np.float32)


@pytest.mark.parametrize("cfg", [{}, MULTI], ids=["descent", "multi_noise"])
def test_seeded_runs_are_bit_identical(cfg):
    actions = random_actions(11, 300)
    a, b = make(**cfg), make(**cfg)
    obs_a, rew_a, flags_a = fly(a, 3, actions)
    obs_b, rew_b, flags_b = fly(b, 3, actions)
    assert np.array_equal(obs_a, obs_b)
    assert np.array_equal(rew_a, rew_b)
    assert flags_a == flags_b
    # same env, another episode in between (other seed, other actions, a linking start)
    fly(a, 5, random_actions(12, 137))
    a.reset(options={"state": {"u": 12.0, "w": -1.0, "theta": 0.7, "q": 1.0}})
    for act in random_actions(13, 40):
        a.step(act)
    obs_c, rew_c, flags_c = fly(a, 3, actions)
    assert np.array_equal(obs_a, obs_c)
    assert np.array_equal(rew_a, rew_c)
    assert flags_a == flags_c


def test_noise_starts_depend_on_seed_and_stay_in_range():
    env = make(airspeed_noise=1.0, gamma_noise=0.2)
    speeds, gammas = [], []
    for seed in range(20):
        obs, info = env.reset(seed=seed)
        assert 14.0 <= info["airspeed"] <= 16.0
        assert math.hypot(obs[U], obs[W]) == pytest.approx(info["airspeed"], rel=1e-6)
        # body alpha stays at the trim alpha; the flight path angle moves the pitch.
        assert info["alpha"] == pytest.approx(ALPHA0, abs=1e-9)
        gamma = info["pitch"] - ALPHA0
        assert abs(gamma) <= 0.2 + 1e-12
        speeds.append(info["airspeed"])
        gammas.append(gamma)
    assert len(set(np.round(speeds, 9))) == 20
    assert len(set(np.round(gammas, 9))) == 20
    assert max(speeds) - min(speeds) > 1.0 and max(gammas) - min(gammas) > 0.2
    # the same seed gives the same start
    _, info = env.reset(seed=7)
    assert info["airspeed"] == speeds[7] and info["pitch"] - ALPHA0 == gammas[7]


def test_no_noise_start_is_the_published_trim():
    env = make()
    obs, info = env.reset(seed=0)
    assert info["airspeed"] == pytest.approx(15.0, abs=1e-9)
    assert info["alpha"] == pytest.approx(ALPHA0, abs=1e-9)
    assert info["pitch"] == pytest.approx(ALPHA0, abs=1e-9)
    assert obs[U] == pytest.approx(15.0 * math.cos(ALPHA0), abs=1e-5)
    assert obs[W] == pytest.approx(15.0 * math.sin(ALPHA0), abs=1e-5)
    assert abs(obs[X]) < 1e-6 and abs(obs[Z]) < 1e-6


# ------------------------------------------------------------------ manoeuvre ends


def test_descent_ends_at_x_lim_with_the_published_reward():
    env = make(manoeuvre="descent")
    env.reset(seed=0)
    z_max = 0.0
    for n in range(1, 1001):  # noqa: B007 - n is checked after the loop
        obs, r, term, trunc, info = env.step(trim_action())
        z_max = max(z_max, float(obs[Z]))
        assert not trunc
        if term:
            break
        assert r == 0.0 and info["end_reason"] is None
    assert term, "descent under trim controls did not end within 1000 steps"
    assert info["end_reason"] == "x_lim" and info["steps"] == n
    assert obs[X] > 30.0
    z = float(obs[Z])
    k = (float(obs[U]) ** 2 + float(obs[4]) ** 2 + float(obs[W]) ** 2) / 15.0**2
    expected = (1.0 - 0.0 * abs(info["pitch"])) * z / (k * (1.0 + 1.0 * (z_max - z)))
    assert r == pytest.approx(expected, rel=1e-5)
    assert info["terms"]["z_max"] == pytest.approx(z_max, abs=1e-5)


def test_descent_waypoint_term_is_paid_every_step():
    env = make(manoeuvre="descent", **WAYPOINTS)
    env.reset(seed=0)
    for _ in range(20):
        obs, r, term, _, _ = env.step(trim_action())
        assert not term
        x, z = float(obs[X]), float(obs[Z])
        expected = 0.15 * sum(1.0 / (math.hypot(x - xi, z - zi) + 0.01)
                              for xi, zi in WAYPOINTS["waypoints"] if x <= xi)
        assert r == pytest.approx(expected, rel=1e-5)
        assert r > 0


def test_climb_ends_at_x_lim_with_height_plus_10():
    env = make(manoeuvre="climb")
    env.reset(seed=0)
    observations, (obs, r, term, trunc, info) = run_until_end(
        env, np.array([0.0, 1.0], np.float32))
    assert term and not trunc
    assert info["end_reason"] == "x_lim"
    assert obs[X] > 30.0
    assert all(o[U] >= 7.0 for o in observations)
    assert r == pytest.approx(-float(obs[Z]) + 10.0, abs=1e-5)


def test_hover_ends_at_step_250_with_the_closeness_score():
    env = make(manoeuvre="hover")
    env.reset(seed=0)
    observations, (obs, r, term, trunc, info) = run_until_end(env, trim_action())
    assert len(observations) == 250
    assert term and not trunc
    assert info["end_reason"] == "hover_time" and info["steps"] == 250
    expected = (100.0 / (1 + abs(float(obs[Q]))) / (1 + abs(math.pi / 2 - info["pitch"]))
                / (1 + abs(float(obs[U]))) / (1 + abs(float(obs[W]))))
    assert r == pytest.approx(expected, rel=1e-5)


def test_max_steps_truncates():
    env = make(max_steps=5)
    env.reset(seed=0)
    for n in range(1, 6):
        _, r, term, trunc, info = env.step(trim_action())
        assert not term
        assert r == 0.0
        assert trunc == (n == 5)
        assert info["end_reason"] == ("max_steps" if n == 5 else None)
        assert info["steps"] == n
        assert info["diverged"] is False


def test_info_keys():
    keys = {"alpha", "airspeed", "pitch", "elevator", "throttle", "terms", "end_reason",
            "diverged", "manoeuvre", "steps"}
    env = make()
    _, info = env.reset(seed=0)
    assert keys <= set(info)
    assert info["steps"] == 0 and info["end_reason"] is None and info["diverged"] is False
    assert info["manoeuvre"] == "descent"
    _, _, _, _, info = env.step(trim_action())
    assert keys <= set(info)
    assert info["steps"] == 1 and isinstance(info["terms"], dict)


def test_a_level_descent_ends_at_x_lim_saying_it_did_not_drop():
    env = make()
    env.reset(seed=0)
    done, info = False, {}
    while not done:
        _, _, terminated, truncated, info = env.step(trim_action())
        assert info["missed"] is None or terminated
        done = terminated or truncated
    assert info["end_reason"] == "x_lim" and not info["success"]
    # level at trim it ends a little above the start, so it says it climbed
    assert re.fullmatch(r"(dropped \d+\.\d m < 10 m|climbed \d+\.\d m, no 10 m drop)",
                        info["missed"]), info["missed"]


# ------------------------------------------------------------------ several manoeuvres


def test_multi_manoeuvre_alternation_and_one_hot():
    env = make(**MULTI)

    def check(obs, info, name):
        assert info["manoeuvre"] == name
        expected = [1.0, 0.0] if name == "hover" else [0.0, 1.0]
        np.testing.assert_array_equal(obs[-2:], np.array(expected, np.float32))

    for name in ("hover", "descent", "hover", "descent"):
        obs, info = env.reset()
        check(obs, info, name)
        obs, _, _, _, info = env.step(trim_action())
        check(obs, info, name)
    obs, info = env.reset(options={"manoeuvre": "descent"})
    check(obs, info, "descent")
    obs, info = env.reset(options={"manoeuvre": "hover"})
    check(obs, info, "hover")
    env.reset()
    obs, info = env.reset(seed=4)
    check(obs, info, "hover")
    obs, info = env.reset()
    check(obs, info, "descent")
    with pytest.raises(ValueError):
        env.reset(options={"manoeuvre": "climb"})


def test_multi_manoeuvre_reward_follows_the_demanded_manoeuvre():
    env = make(manoeuvres=["hover", "descent"], reduced_observation=True)
    env.reset(seed=0)
    _, (_, _, term, _, info) = run_until_end(env, trim_action())
    assert term and info["manoeuvre"] == "hover" and info["end_reason"] == "hover_time"
    env.reset()
    _, (obs, _, term, _, info) = run_until_end(env, trim_action())
    assert term and info["manoeuvre"] == "descent" and info["end_reason"] == "x_lim"
    assert obs[0] > 30.0  # reduced: x first


# ------------------------------------------------------------------ linking starts


def test_linking_start_from_a_given_state():
    env = make()
    obs, info = env.reset(options={"state": {"u": 10.0, "w": 2.0, "theta": 1.2, "q": 0.3}})
    assert abs(obs[X]) < 1e-6 and abs(obs[1]) < 1e-6 and abs(obs[Z]) < 1e-6
    assert obs[U] == pytest.approx(10.0, abs=1e-6)
    assert obs[W] == pytest.approx(2.0, abs=1e-6)
    assert obs[Q] == pytest.approx(0.3, abs=1e-6)
    assert info["pitch"] == pytest.approx(1.2, abs=1e-9)
    assert info["alpha"] == pytest.approx(math.atan2(2.0, 10.0), abs=1e-9)
    # controls default to the trim ones
    assert info["elevator"] == pytest.approx(ETA0, abs=1e-12)
    assert info["throttle"] == pytest.approx(TAU0, abs=1e-12)
    np.testing.assert_allclose(obs[[QJ, QW]], [math.sin(0.6), math.cos(0.6)], atol=1e-6)


@pytest.mark.parametrize("theta", [2.5, -2.5, 3.0])
def test_linking_start_beyond_90_degrees(theta):
    # JSBSim stores such a pitch as flipped Euler angles; the env must give it back unflipped.
    # (hover: the descent would end at once, nose up beyond 89 deg)
    env = make(manoeuvre="hover")
    obs, info = env.reset(options={"state": {"u": 10.0, "w": 2.0, "theta": theta, "q": 0.3}})
    assert info["pitch"] == pytest.approx(theta, abs=1e-9)
    assert obs[U] == pytest.approx(10.0, abs=1e-6) and obs[W] == pytest.approx(2.0, abs=1e-6)
    assert abs(obs[X]) < 1e-6 and abs(obs[Z]) < 1e-6
    # and the pitch stays continuous over the next steps (q = 0.3 rad/s for 0.05 s)
    pitches = [info["pitch"]]
    for _ in range(5):
        _, _, _, _, info = env.step(trim_action())
        pitches.append(info["pitch"])
    steps = np.angle(np.exp(1j * np.diff(pitches)))
    assert np.all(np.abs(steps) < 0.02)


@pytest.mark.parametrize("previous", [math.pi / 2, -math.pi / 2])
@pytest.mark.parametrize("theta", [3.0, 2.0, -2.0, math.pi])
def test_linking_start_beyond_90_degrees_after_a_vertical_start(previous, theta):
    # A start at exactly ±90° (e.g. a hover test begun vertical) must not spoil the next one.
    env = make(manoeuvre="hover")
    env.reset(seed=0, options={"state": {"u": 10.0, "w": 0.0, "theta": previous}})
    for _ in range(5):
        env.step(trim_action())
    _, info = env.reset(options={"state": {"u": 10.0, "w": 0.0, "theta": theta}})
    assert info["pitch"] == pytest.approx(theta, abs=1e-9)
    for _ in range(10):
        obs, _, _, _, info = env.step(trim_action())
    # the nose points backwards (|theta| > 90°): 0.1 s at 10 m/s goes about 10 cos(theta) m/s·0.1 s
    assert obs[X] == pytest.approx(10.0 * math.cos(theta) * 0.1, abs=0.1)


def test_linking_start_rebases_position_mid_flight():
    env = make(manoeuvres=["descent", "hover"], reduced_observation=True)
    env.reset(seed=0)
    for _ in range(50):
        obs, *_ = env.step(trim_action())
    assert obs[0] > 5.0
    obs, info = env.reset(options={"manoeuvre": "hover",
                                   "state": {"u": float(obs[2]), "w": float(obs[3]),
                                             "theta": 0.1, "q": float(obs[6])}})
    assert info["manoeuvre"] == "hover"
    assert abs(obs[0]) < 1e-6 and abs(obs[1]) < 1e-6
    np.testing.assert_array_equal(obs[-2:], np.array([0.0, 1.0], np.float32))


# ------------------------------------------------------------------ divergence


def test_divergence_by_position_bound_truncates_with_finite_obs():
    # 15 m/s trim flight with x_lim out of reach: x passes the 1000 m observation bound after
    # ~67 s. That state counts as diverged: truncated, reward 0, last finite observation.
    env = make(manoeuvre="descent", x_lim=5000.0, max_steps=20000)
    env.reset(seed=0)
    prev = None
    for _ in range(1, 12001):
        obs, r, term, trunc, info = env.step(trim_action())
        if term or trunc:
            break
        prev = obs
    assert trunc and not term, "did not diverge"
    assert info["diverged"] is True and info["end_reason"] == "diverged"
    assert r == 0.0
    assert np.isfinite(obs).all()
    np.testing.assert_array_equal(obs, prev)  # the last observation within bounds
    assert env.observation_space.contains(obs)
    assert 990.0 < obs[X] <= 1000.0
    obs, info = env.reset()
    assert np.isfinite(obs).all() and abs(obs[X]) < 1e-6 and info["diverged"] is False
    obs, r, term, trunc, info = env.step(trim_action())
    assert np.isfinite(obs).all() and not (term or trunc)


def test_divergence_by_airspeed_truncates_with_finite_obs():
    # Starts above the model's 60 m/s validity are refused, so a sharp 10 m/s updraft gust
    # takes a 55 m/s start, diving nose down, past it within the first step.
    # (A start at 59.5 m/s does not get above 60 m/s by itself: at that speed the thrust fit is
    # -21.8 N at full throttle and the drag 38 N, so the aircraft decelerates at ~5 g.)
    with pytest.raises(ValueError, match="outside the envelope: airspeed 65"):
        MXSEnv("turnaround").reset(options={"state": {"u": 65.0, "w": 0.0, "theta": -1.5}})
    env = make(manoeuvre="turnaround")
    gust = {"gust": {"down": -10.0, "start": 0.0, "rise": 0.01, "hold": 1.0, "fall": 0.5}}
    obs0, _ = env.reset(options={"state": {"u": 55.0, "w": 0.0, "theta": -1.5}, "wind": gust})
    obs, r, term, trunc, info = env.step(np.array([0.0, 1.0], np.float32))
    assert trunc and not term
    assert info["diverged"] is True and info["end_reason"] == "diverged"
    assert r == 0.0
    assert np.isfinite(obs).all()
    np.testing.assert_array_equal(obs, obs0)
    obs, info = env.reset()
    assert np.isfinite(obs).all() and info["diverged"] is False
    assert info["airspeed"] == pytest.approx(15.0, abs=1e-9)
    for _ in range(10):
        obs, r, term, trunc, info = env.step(trim_action())
        assert np.isfinite(obs).all() and not trunc and info["diverged"] is False


def test_steep_dive_from_59_5_mps_stays_below_60_and_finite():
    # The brief's scenario: within 300 steps the env must not produce a non-finite observation,
    # and it ends cleanly (here the aircraft brakes and loops; turnaround ends on x < 0).
    env = make(manoeuvre="turnaround")
    env.reset(options={"state": {"u": 59.5, "w": 0.0, "theta": -1.5}})
    for _ in range(300):
        obs, r, term, trunc, info = env.step(np.array([0.0, 1.0], np.float32))
        assert np.isfinite(obs).all() and math.isfinite(r)
        if term or trunc:
            break
        assert info["airspeed"] <= 60.0
    env.reset()


# ------------------------------------------------------------------ render


def test_render_ansi():
    env = make(render_mode="ansi")
    env.reset(seed=0)
    env.step(trim_action())
    text = env.render()
    assert isinstance(text, str)
    assert "x=" in text and "\n" not in text.strip()


def test_render_rgb_array():
    env = make(render_mode="rgb_array")
    env.reset(seed=0)
    for _ in range(10):
        env.step(trim_action())
    frame = env.render()
    assert isinstance(frame, np.ndarray) and frame.dtype == np.uint8
    assert frame.ndim == 3 and frame.shape[2] == 3 and frame.shape[0] > 8 and frame.shape[1] > 8
    assert frame.std() > 0  # not blank


# ------------------------------------------------------------------ vector envs


# A worker started by forkserver or spawn has not imported jsbsim_mxs (the id is registered on
# import), so it must be named as "module:id"; a fork worker inherits the registry.
SPAWN_ID = "jsbsim_mxs:" + ENV_ID


@pytest.mark.parametrize(("mode", "env_id", "vector_kwargs"), [
    ("sync", ENV_ID, {}),
    ("async", ENV_ID, {}),
    ("async", SPAWN_ID, {"context": "forkserver"}),
], ids=["sync", "async", "async_forkserver"])
def test_gymnasium_vector_env_autoreset(mode, env_id, vector_kwargs):
    venv = gym.make_vec(env_id, num_envs=2, vectorization_mode=mode,
                        vector_kwargs=vector_kwargs, max_steps=20)
    try:
        obs, _ = venv.reset(seed=[1, 2])
        assert obs.shape == (2, 13) and obs.dtype == np.float32
        actions = random_actions(5, 100).reshape(50, 2, 2)
        ends = 0
        prev_done = np.zeros(2, bool)
        for a in actions:
            obs, rew, term, trunc, _ = venv.step(a)
            assert obs.shape == (2, 13) and np.isfinite(obs).all() and np.isfinite(rew).all()
            # next-step autoreset: the step after an end returns a fresh start at the origin
            for i in np.flatnonzero(prev_done):
                assert abs(obs[i, X]) < 1e-6 and rew[i] == 0.0
            prev_done = term | trunc
            ends += int(prev_done.sum())
        assert ends >= 2
    finally:
        venv.close()


@pytest.mark.parametrize(("cls", "env_id", "start_method"), [
    ("dummy", ENV_ID, None),
    ("subproc", SPAWN_ID, None),  # SB3's default start method: forkserver
    ("subproc", ENV_ID, "fork"),
], ids=["dummy", "subproc_forkserver", "subproc_fork"])
def test_sb3_vec_envs(cls, env_id, start_method):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    vec_cls = DummyVecEnv if cls == "dummy" else SubprocVecEnv
    vec_kwargs = {"start_method": start_method} if start_method else None
    venv = make_vec_env(env_id, n_envs=2, seed=0, vec_env_cls=vec_cls, vec_env_kwargs=vec_kwargs,
                        env_kwargs={"max_steps": 20, "reduced_observation": True})
    try:
        obs = venv.reset()
        assert obs.shape == (2, 7)
        ends = 0
        for a in random_actions(6, 100).reshape(50, 2, 2):
            obs, rew, done, infos = venv.step(a)
            assert obs.shape == (2, 7) and np.isfinite(obs).all() and np.isfinite(rew).all()
            for i in np.flatnonzero(done):
                ends += 1
                assert "terminal_observation" in infos[i]
                assert np.isfinite(infos[i]["terminal_observation"]).all()
                assert abs(obs[i, 0]) < 1e-6  # auto-reset to the start
        assert ends >= 2
    finally:
        venv.close()


# ------------------------------------------------------------------ agreement with the reference


def test_env_flies_like_the_reference_model():
    env = make(manoeuvre="hover")
    _, info = env.reset(seed=0)
    actions = random_actions(2024, 200)
    eta, controls, xz, pitch = ETA0, [], [], []
    assert info["elevator"] == pytest.approx(eta, abs=1e-15)
    for a in actions:
        # MODEL.md: eta <- clip(eta + a_eta dt, ±30°), tau <- a_tau (float32-rounded actions)
        eta = min(max(eta + float(a[0]) * 0.01, -MAX_ELEV), MAX_ELEV)
        tau = float(a[1])
        controls.append((eta, tau))
        obs, _, term, trunc, info = env.step(a)
        assert not (term or trunc)
        assert info["elevator"] == eta and info["throttle"] == tau
        xz.append((float(obs[X]), float(obs[Z])))
        pitch.append(info["pitch"])
    ref = ReferenceModel(FITS).integrate(published_start(FITS), np.array(controls), substeps=20)
    xz = np.array(xz)
    pos_err = np.hypot(xz[:, 0] - ref[:, 0], xz[:, 1] - ref[:, 1])
    pitch_err = np.degrees(np.abs(np.angle(np.exp(1j * (np.array(pitch) - ref[:, 4])))))
    assert pos_err.max() < 0.05, f"position error {pos_err.max():.4f} m"
    assert pitch_err.max() < 0.5, f"pitch error {pitch_err.max():.3f} deg"
    assert np.hypot(*ref[-1, :2]) > 20.0  # it really flew the 2 s


def test_run_g_start_noise_rotates_the_body_velocity() -> None:
    """Published run G: airspeed 15 +- 1, alpha = trim +- 0.2 rad, pitch left at trim."""
    from jsbsim_mxs.training.config import load_preset

    env = MXSEnv(**load_preset("G").env_kwargs())
    trim_alpha = env._trim[0]
    alphas, speeds = [], []
    for seed in range(40):
        env.reset(seed=seed)
        s = env.sim.state()
        speeds.append(math.hypot(s[3], s[5]))
        alphas.append(math.atan2(s[5], s[3]) - trim_alpha)
        assert env.sim.pitch == pytest.approx(trim_alpha, abs=1e-9)
    assert 14.0 <= min(speeds) < 14.5 and 15.5 < max(speeds) <= 16.0
    assert -0.2 <= min(alphas) < -0.15 and 0.15 < max(alphas) <= 0.2


def test_gamma_noise_moves_the_pitch_and_keeps_alpha() -> None:
    env = MXSEnv("descent", gamma_noise=0.2)
    trim_alpha = env._trim[0]
    pitches = []
    for seed in range(20):
        env.reset(seed=seed)
        s = env.sim.state()
        assert math.atan2(s[5], s[3]) == pytest.approx(trim_alpha, abs=1e-9)
        pitches.append(env.sim.pitch - trim_alpha)
    assert max(map(abs, pitches)) <= 0.2 and max(pitches) - min(pitches) > 0.2
