"""Wind, gusts and turbulence: the physics through JSBSim, the env's options and bad specs."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from jsbsim_mxs.aero.wind import SEVERITIES, WindRanges, milspec_low_altitude, parse_wind
from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.flight.sim import Simulator, Start

TRIM_ACTION = np.array([0.0, 0.2433], np.float32)


def fly(env: MXSEnv, options: dict | None, steps: int, seed: int = 0) -> list[dict]:
    """Seeded episode with a fixed doublet-like action sequence; one record per step."""
    obs, info = env.reset(seed=seed, options=options)
    rng = np.random.default_rng(7)
    rates = rng.uniform(-0.5, 0.5, steps).astype(np.float32)
    out = [{"obs": obs, **info}]
    for k in range(steps):
        obs, _, term, trunc, info = env.step(np.array([rates[k], 0.2433], np.float32))
        s = env.sim.state()
        out.append({"obs": obs, "x": s[0], "z": s[2], **info})
        if term or trunc:
            break
    return out


@pytest.fixture(scope="module")
def hover_env() -> MXSEnv:
    return MXSEnv("hover", hover_steps=1000)  # a manoeuvre that does not end early


@pytest.mark.parametrize(("steady", "shift"), [({"north": -3.0}, (-3.0, 0.0)),
                                               ({"north": 3.0}, (3.0, 0.0)),
                                               ({"down": -1.0}, (0.0, -1.0))])
def test_steady_wind_leaves_air_relative_flight_and_shifts_the_track(hover_env, steady, shift):
    calm = fly(hover_env, None, 300)
    windy = fly(hover_env, {"wind": {"steady": steady}}, 300)
    assert len(calm) == len(windy) == 301
    for k, (c, w) in enumerate(zip(calm, windy, strict=True)):
        # Air-relative flight identical (to the planet's curvature, below 1e-6)...
        for key in ("airspeed", "alpha", "pitch", "elevator"):
            assert w[key] == pytest.approx(c[key], abs=1e-6), (k, key)
        assert w["wind"] == pytest.approx(shift, abs=1e-9)
        if k:
            # ... and the ground track moved by exactly the wind times the time. Positions on
            # the 6.4e8 m planet carry about 1e-7 m of rounding (one ulp of the radius), hence
            # 5e-6 m over 300 steps.
            t = 0.01 * k
            assert w["x"] - c["x"] == pytest.approx(shift[0] * t, abs=5e-6)
            assert w["z"] - c["z"] == pytest.approx(shift[1] * t, abs=5e-6)


def test_start_is_air_relative_in_any_wind(hover_env):
    _, calm = hover_env.reset(seed=0)
    obs, windy = hover_env.reset(seed=0, options={"wind": {"steady": {"north": -3, "down": 1}}})
    assert windy["airspeed"] == pytest.approx(15.0, abs=1e-9)
    assert windy["alpha"] == pytest.approx(calm["alpha"], abs=1e-12)
    # ground-relative body velocity = air-relative + wind in body axes
    theta = calm["pitch"]
    u_air = 15.0 * math.cos(calm["alpha"])
    assert obs[3] == pytest.approx(u_air - 3 * math.cos(theta) - math.sin(theta), abs=1e-5)


def test_vertical_gust_first_effect_on_alpha_is_atan_of_gust_over_speed():
    """A 2 m/s downward gust rising within one 2.5 ms frame lowers alpha by atan(w_g / V),
    read in the frame it arrives, before the aircraft answers (it does within the next frame:
    the lift lost then accelerates it downwards at almost 5 g)."""
    sim = Simulator()
    start = Start(15.0 * math.cos(0.036), 15.0 * math.sin(0.036), 0.036, elevator=-0.068,
                  throttle=0.243)
    gust = parse_wind({"gust": {"down": 2.0, "start": 0.1, "rise": 0.0025, "hold": 1.0}})
    alphas = []
    for wind in (parse_wind(None), gust):
        sim.reload()
        sim.reset(start, wind)
        for _ in range(10):  # to t = 0.1 s: the gust is triggered before the next frame
            sim.step()
        for _ in range(2):  # the trigger frame (the profile starts at 0), then the full gust
            if sim._gust_at is not None:
                sim._maybe_start_gust()
            sim.fdm.run()
        alphas.append((sim.fdm["aero/alpha-rad"], sim.airspeed))
    (a_calm, v), (a_gust, _) = alphas
    assert a_gust - a_calm == pytest.approx(-math.atan(2.0 / v), rel=2e-3)


def test_turbulence_same_seed_same_different_seed_different():
    env = MXSEnv("hover", hover_steps=1000, wind={"turbulence": {"severity": "moderate"}})
    a, b = fly(env, None, 200, seed=3), fly(env, None, 200, seed=3)
    c = fly(env, None, 200, seed=4)
    assert [r["wind"] for r in a] == [r["wind"] for r in b]
    assert all(np.array_equal(ra["obs"], rb["obs"]) for ra, rb in zip(a, b, strict=True))
    assert [r["wind"] for r in a] != [r["wind"] for r in c]
    assert max(abs(r["wind"][1]) for r in a) > 0.1


@pytest.mark.parametrize("model", ["dryden", "tustin"])
def test_turbulence_intensity_matches_milspec(model):
    """Pooled over 8 flights of 40 s after a 20 s warm-up each (about 160 independent
    samples of the vertical component, 30 of the along-wind one): sigma_w within 15% of
    MIL-F-8785C's 0.1 W20 and sigma_u within 35%. tools/measure_turbulence.py measures it with
    ten times the data (see docs/WIND.md)."""
    from jsbsim_mxs.flight.turbulence import measure

    (row,) = measure(seeds=8, seconds=60.0, warmup=20.0, models=(model,),
                     severities=("moderate",))
    assert row["sigma_w_measured"] == pytest.approx(row["sigma_w_milspec"], rel=0.15)
    assert row["sigma_u_measured"] == pytest.approx(row["sigma_u_milspec"], rel=0.35)


def test_wind_survives_resets_and_reloads():
    spec = {"steady": {"north": -2.5, "down": 0.5}}
    env = MXSEnv("climb", reduced_observation=True, wind=spec)
    _, info = env.reset(seed=1)
    assert info["wind"] == pytest.approx((-2.5, 0.5), abs=1e-9)
    for _ in range(3):
        env.reset()
        _, _, _, _, info = env.step(TRIM_ACTION)
        assert info["wind"] == pytest.approx((-2.5, 0.5), abs=1e-9)
    # an episode's own wind is for that episode only
    _, info = env.reset(options={"wind": {}})
    assert info["wind"] == pytest.approx((0.0, 0.0), abs=1e-9)
    _, info = env.reset(seed=2)
    assert info["wind"] == pytest.approx((-2.5, 0.5), abs=1e-9)
    copy = pickle.loads(pickle.dumps(env))
    _, info = copy.reset(seed=2)
    assert info["wind"] == pytest.approx((-2.5, 0.5), abs=1e-9)


def test_limits_use_air_relative_velocity():
    # A 5 m/s headwind: ground speed 10 m/s, airspeed 15 m/s. The climb's u < 7 limit reads
    # the air-relative u, so the climb does not "fail" at once.
    env = MXSEnv("climb", reduced_observation=True, wind={"steady": {"north": -5.0}})
    env.reset(seed=0)
    for _ in range(20):
        obs, _, term, _, info = env.step(np.array([0.0, 0.6], np.float32))
        assert not term, info["end_reason"]
    assert obs[2] < 11.0 and info["airspeed"] > 14.0


def test_wind_randomisation_is_seeded_and_in_range():
    ranges = {"steady": {"north": [-3, 3], "down": [-1, 1]},
              "gust": {"probability": 0.5, "down": [-2, 2], "start": [0.5, 4],
                       "rise": [0.3, 1], "hold": [0, 0.5], "fall": [0.3, 1]},
              "turbulence": {"severity": ["none", "light", "moderate"]}}
    draws = [WindRanges(ranges).draw(np.random.default_rng(5)) for _ in range(2)]
    assert draws[0] == draws[1]
    rng = np.random.default_rng(0)
    winds = [WindRanges(ranges).draw(rng) for _ in range(200)]
    assert all(-3 <= w.north <= 3 and -1 <= w.down <= 1 for w in winds)
    gusts = [w.gust for w in winds if w.gust is not None]
    assert 60 < len(gusts) < 140 and all(0.5 <= g.start <= 4 for g in gusts)
    assert {w.turbulence.severity for w in winds if w.turbulence} == {"light", "moderate"}
    env = MXSEnv("descent", wind_randomisation=ranges)
    specs = [env.reset(seed=9)[1]["wind_spec"], env.reset()[1]["wind_spec"]]
    assert specs == [env.reset(seed=9)[1]["wind_spec"], env.reset()[1]["wind_spec"]]


@pytest.mark.parametrize(("spec", "message"), [
    ({"steady": {"north": -3, "east": 1}}, "wind.steady: unknown key 'east'"),
    ({"breeze": {}}, "wind: unknown key 'breeze'"),
    ({"steady": {"north": float("nan")}}, "wind.steady.north: must be a finite number"),
    ({"steady": {"down": 50}}, "wind.steady.down: must be a finite number within -10..10"),
    ({"steady": {"north": "3"}}, "wind.steady.north: must be a number"),
    ({"gust": {"down": 2, "rise": 0}}, "wind.gust.rise"),
    ({"turbulence": {"model": "von karman", "severity": "light"}}, "wind.turbulence.model"),
    ({"turbulence": {"severity": "extreme"}}, "wind.turbulence.severity"),
    ({"turbulence": {"model": "dryden"}}, "needs a severity"),
    ({"turbulence": {"severity": "light", "height": 1000}}, "wind.turbulence.height"),
    ([1, 2], "wind: must be a mapping"),
])
def test_bad_wind_specs_are_one_line_value_errors(spec, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(".", r"\.")) as e:
        MXSEnv("descent", wind=spec)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("ranges", [{"steady": {"north": [3, -3]}},
                                    {"gust": {"probability": 1.5}},
                                    {"turbulence": {"severity": []}},
                                    {"turbulence": {"severity": ["light", "gale"]}}])
def test_bad_randomisation_specs(ranges):
    with pytest.raises(ValueError, match="wind_randomisation"):
        MXSEnv("descent", wind_randomisation=ranges)


def test_air_data_observation():
    env = MXSEnv("climb", reduced_observation=True, air_data=True,
                 wind={"steady": {"north": -3.0}})
    obs, info = env.reset(seed=0)
    assert env.observation_names[-2:] == ("airspeed", "alpha") and obs.shape == (9,)
    assert obs[-2] == pytest.approx(15.0, abs=1e-5)
    assert obs[-1] == pytest.approx(info["alpha"], abs=1e-6)
    assert env.observation_space.contains(obs)
    assert MXSEnv("climb", reduced_observation=True).observation_space.shape == (7,)


def test_milspec_reference_numbers():
    # MIL-F-8785C at 30 m (98.4 ft): sigma_w = 0.1 W20, L_w = h.
    ref = milspec_low_altitude("moderate", 30.0)
    assert ref["sigma_w"] == pytest.approx(0.1 * 30 * 0.514444)
    assert ref["L_w"] == pytest.approx(30.0)
    assert ref["sigma_u"] / ref["sigma_w"] == pytest.approx((0.177 + 0.000823 * 98.425) ** -0.4)
    assert set(SEVERITIES) == {"light", "moderate", "severe"}


def test_turbulence_flies_at_its_height_and_calm_at_the_usual_altitude():
    sim = Simulator()
    start = Start(15.0, 0.5, 0.03)
    sim.reset(start, parse_wind({"turbulence": {"severity": "light", "height": 40.0}}), 1)
    assert sim.fdm["position/h-sl-ft"] * 0.3048 == pytest.approx(40.0, abs=1e-6)
    sim.reset(start)
    assert sim.fdm["position/h-sl-ft"] * 0.3048 == pytest.approx(1000.0, abs=1e-6)
