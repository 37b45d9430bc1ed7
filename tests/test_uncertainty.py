"""The uncertain aircraft: airframe terms through JSBSim against the equations, latency, sensors,
randomisation, the named outdoor condition, and the one declaration every option derives from."""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import jsbsim_mxs  # noqa: F401 - registers the envs
from jsbsim_mxs.aero.airframe import Airframe, parse_airframe
from jsbsim_mxs.aero.model import ReferenceModel
from jsbsim_mxs.envs import options as opts
from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.flight.sim import Simulator, Start
from jsbsim_mxs.flight.trim import find_trim

DOCS = Path(__file__).resolve().parent.parent / "docs"
AIRFRAMES = [
    Airframe(lift=0.85), Airframe(drag=1.15), Airframe(pitching_moment=0.85),
    Airframe(elevator=1.15), Airframe(pitch_damping=0.5), Airframe(thrust=0.9),
    Airframe(cg_x=0.01), Airframe(cg_x=-0.01),
    Airframe(mass=1.1, cg_x=0.008, iyy=0.9, lift=1.1, drag=0.9, pitching_moment=1.1,
             elevator=0.9, pitch_damping=1.1, thrust=1.1),
]


@pytest.fixture(scope="module")
def states():
    rng = np.random.default_rng(7)
    n = 120
    alpha = rng.uniform(-math.pi, math.pi, n)
    speed = rng.uniform(5.0, 25.0, n)
    return (speed * np.cos(alpha), speed * np.sin(alpha), rng.uniform(-4, 4, n),
            rng.uniform(-0.5, 0.5, n), rng.uniform(0, 1, n))


def _jsbsim_forces(sim: Simulator, airframe: Airframe, states) -> np.ndarray:
    sim.set_airframe(airframe)
    out = []
    for u, w, q, eta, tau in zip(*states, strict=True):
        sim.reset(Start(float(u), float(w), 0.0, q=float(q), elevator=float(eta),
                        throttle=float(tau)))
        out.append(sim.forces())
    sim.set_airframe(Airframe())
    return np.array(out)


@pytest.mark.parametrize("airframe", AIRFRAMES, ids=lambda a: ",".join(a.to_spec()))
def test_airframe_changes_forces_as_the_equations_do(fits, sim, states, airframe):
    # The change from nominal, JSBSim against the reference equations with the same terms: the
    # tables' interpolation error cancels, so the bound is tight (1% of the largest change).
    nom, off = _jsbsim_forces(sim, Airframe(), states), _jsbsim_forces(sim, airframe, states)
    held = states  # u, w, q as set (JSBSim holds them to 1e-9, test_fidelity)
    keys = ("fx_body_n", "fz_body_n", "my_cg_nm")
    ref_nom = ReferenceModel(fits).effects(*held)
    ref_off = ReferenceModel(fits, airframe).effects(*held)
    for i, key in enumerate(keys):
        d_ref = ref_off[key] - ref_nom[key]
        d_jsb = off[:, i] - nom[:, i]
        scale = float(np.max(np.abs(d_ref)))
        if scale < 1e-9:  # this term does not move this force
            assert np.max(np.abs(d_jsb)) < 1e-6 * max(1.0, float(np.max(np.abs(nom[:, i]))))
            continue
        assert np.max(np.abs(d_jsb - d_ref)) <= 0.01 * scale, key


@pytest.mark.parametrize("airframe", [Airframe(mass=1.1), Airframe(mass=0.9, cg_x=-0.01),
                                      Airframe(iyy=1.2, cg_x=0.01), Airframe(iyy=0.8)])
def test_mass_cg_and_inertia_are_jsbsims_own(sim, airframe):
    sim.set_airframe(Airframe())
    sim.reset(Start(15.0, 0.5, 0.03))
    m0, _, i0 = sim.mass_properties()
    sim.set_airframe(airframe)
    sim.reset(Start(15.0, 0.5, 0.03))
    mass, cg, iyy = sim.mass_properties()
    sim.set_airframe(Airframe())
    sim.reset(Start(15.0, 0.5, 0.03))
    # JSBSim's own kg/lb/slug constants agree with SI to about 1e-8.
    assert mass == pytest.approx(airframe.mass * m0, rel=2e-8)
    assert cg == pytest.approx(airframe.cg_x, abs=1e-9)
    assert iyy == pytest.approx(airframe.iyy * i0, rel=2e-8)
    assert sim.mass_properties() == (m0, 0.0, i0)


def _reference_trim(model: ReferenceModel, airspeed: float) -> np.ndarray:
    """(alpha, elevator, throttle) with u', w', q' zero in level flight, by Newton's method."""
    def residual(x):
        a, eta, tau = x
        s = np.array([0.0, 0.0, airspeed * math.cos(a), airspeed * math.sin(a), a, 0.0])
        return model.derivatives(s, eta, tau)[2:6:1][[0, 1, 3]]

    x = np.array([0.035, -0.068, 0.24])
    for _ in range(30):
        r = residual(x)
        jac = np.column_stack([(residual(x + dx) - residual(x - dx)) / 2e-6
                               for dx in np.eye(3) * 1e-6])
        x = x - np.linalg.solve(jac, r)
    assert np.max(np.abs(residual(x))) < 1e-9
    return x


def test_heavier_airframe_trims_with_the_thrust_the_equations_give(fits):
    # +10 % mass: more lift needed, so more alpha, more drag, more throttle.
    sim = Simulator()
    nominal = find_trim(sim, 15.0)
    sim.set_airframe(Airframe(mass=1.1))
    heavy = find_trim(sim, 15.0)
    ref_nom = _reference_trim(ReferenceModel(fits), 15.0)
    ref_heavy = _reference_trim(ReferenceModel(fits, Airframe(mass=1.1)), 15.0)
    d_jsb = heavy.throttle - nominal.throttle
    d_ref = ref_heavy[2] - ref_nom[2]
    model = ReferenceModel(fits)
    more_thrust = float(model.thrust(heavy.throttle, 15.0) - model.thrust(nominal.throttle, 15.0))
    print(f"\n+10% mass at 15 m/s: throttle +{d_jsb:.5f} (equations +{d_ref:.5f}), thrust "
          f"+{more_thrust:.4f} N, alpha +{math.degrees(heavy.alpha - nominal.alpha):.3f} deg")
    assert d_jsb > 1e-3 and more_thrust > 0.01  # measurably more throttle and thrust
    assert d_jsb == pytest.approx(d_ref, rel=0.02)
    assert heavy.alpha - nominal.alpha == pytest.approx(ref_heavy[0] - ref_nom[0], rel=0.02)


def _fly(env, actions, seed=0):
    obs, info = env.reset(seed=seed)
    rows, elev = [obs], []
    for a in actions:
        obs, _, term, trunc, info = env.step(a)
        rows.append(obs)
        elev.append(info["elevator"])
        if term or trunc:
            break
    return np.array(rows), np.array(elev), info


ACTIONS = [np.array([0.8 * math.sin(0.07 * i), 0.3 + 0.5 * (i % 40 > 20)], np.float32)
           for i in range(150)]


@pytest.mark.parametrize("k", [1, 2, 5])
def test_latency_delays_the_elevator_by_exactly_k_steps(k):
    base = MXSEnv("hover", reduced_observation=True)
    late = MXSEnv("hover", reduced_observation=True, latency=k)
    _, e0, _ = _fly(base, ACTIONS)
    _, ek, _ = _fly(late, ACTIONS)
    trim = e0[0] - ACTIONS[0][0] * 0.01
    np.testing.assert_array_equal(ek[:k], np.full(k, trim))  # held while the first is in flight
    np.testing.assert_array_equal(ek[k:], e0[:len(ek) - k])


def test_nominal_options_fly_bit_identically():
    plain = MXSEnv("climb", reduced_observation=True)
    explicit = MXSEnv("climb", reduced_observation=True, airframe={}, airframe_randomisation={},
                      latency=0, sensor_noise=0.0, sensor_bias=0.0, condition="")
    a, _, _ = _fly(plain, ACTIONS)
    b, _, _ = _fly(explicit, ACTIONS)
    np.testing.assert_array_equal(a, b)
    assert explicit.sim.airframe.nominal and explicit._kwargs == plain._kwargs


def test_sensor_noise_has_the_stated_sigma():
    true = MXSEnv("descent", air_data=True)
    noisy = MXSEnv("descent", air_data=True, sensor_noise=2.0)
    diffs = []
    for seed in range(6):
        a, _, _ = _fly(true, ACTIONS, seed)
        b, _, _ = _fly(noisy, ACTIONS, seed)
        diffs.append((b - a)[:, :])  # the physics is the same: only the observation differs
    d = np.concatenate(diffs)
    names = noisy.observation_names
    for group in ("position", "velocity", "attitude", "rate", "airspeed", "alpha"):
        cols = [i for i, n in enumerate(names) if opts.SENSOR_GROUP[n] == group]
        sigma = 2.0 * opts.SENSOR_TYPICAL[group][0]
        sample = d[:, cols].ravel()
        # Elements at their bounds (the quaternion's qw near 1) are clipped: leave them out.
        if group == "attitude":
            sample = d[:, [names.index("qj")]].ravel()
        assert np.std(sample) == pytest.approx(sigma, rel=0.08), group
        assert abs(np.mean(sample)) < 4 * sigma / math.sqrt(len(sample)), group


def test_sensor_bias_is_fixed_per_episode_and_has_the_stated_sigma():
    true = MXSEnv("climb", reduced_observation=True)
    biased = MXSEnv("climb", reduced_observation=True, sensor_bias=1.0)
    u = biased.observation_names.index("u")
    offsets = []
    for seed in range(200):
        a, _ = true.reset(seed=seed)
        b, _ = biased.reset(seed=seed)
        first = b[u] - a[u]
        a2 = true.step(ACTIONS[0])[0]
        b2 = biased.step(ACTIONS[0])[0]
        assert b2[u] - a2[u] == pytest.approx(first, abs=1e-5)  # the same bias all episode
        offsets.append(first)
    assert np.std(offsets) == pytest.approx(opts.SENSOR_TYPICAL["velocity"][1], rel=0.15)


def test_airframe_randomisation_draws_within_ranges_and_reproduces():
    ranges = {"mass": [0.9, 1.1], "cg_x": [-0.01, 0.01], "thrust": [0.95, 1.0]}
    env = MXSEnv("climb", airframe_randomisation=ranges, latency=[0, 2])
    seen = []
    for seed in range(30):
        _, info = env.reset(seed=seed)
        spec = info["airframe"]
        assert 0.9 <= spec["mass"] <= 1.1 and -0.01 <= spec["cg_x"] <= 0.01
        assert 0.95 <= spec["thrust"] <= 1.0 and 0 <= info["latency"] <= 2
        seen.append((spec["mass"], info["latency"]))
    assert len({s[1] for s in seen}) == 3 and len({s[0] for s in seen}) == 30
    again = [(env.reset(seed=s)[1]["airframe"]["mass"], env.reset(seed=s)[1]["latency"])
             for s in range(30)]
    assert again == seen


def test_outdoor_condition_sets_its_options():
    env = MXSEnv("climb", condition="outdoor")
    assert env.sensor_noise == 1.0 and env.latency_range == (0, 2)
    assert env.airframe_ranges["cg_x"] == (-0.01, 0.01)
    _, info = env.reset(seed=3)
    assert info["wind_spec"]["turbulence"]["severity"] == "moderate"
    with pytest.raises(ValueError, match="condition 'outdoor' sets latency"):
        MXSEnv("climb", condition="outdoor", latency=3)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"airframe": {"mass": 0.0}}, "mass must be within 0.2..5"),
    ({"airframe": {"weight": 1.0}}, "unknown airframe term 'weight'"),
    ({"airframe": [1.1]}, "airframe must be a table"),
    ({"airframe_randomisation": {"mass": [1.2, 1.1]}}, "mass must be a .low, high. pair"),
    ({"airframe_randomisation": {"cg_x": [-0.5, 0.0]}}, "cg_x range"),
    ({"latency": -1}, "latency must be an integer in 0..10"),
    ({"latency": [2, 1]}, "low <= high"),
    ({"latency": 1.5}, "latency must be"),
    ({"sensor_noise": -1.0}, "sensor_noise must be a number in 0..10"),
    ({"sensor_bias": float("nan")}, "sensor_bias must be"),
    ({"condition": "indoor"}, "condition must be one of"),
])
def test_bad_uncertainty_options_are_one_line_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MXSEnv("climb", **kwargs)


def test_every_place_derives_from_the_one_declaration():
    from jsbsim_mxs.evaluation import robustness
    from jsbsim_mxs.manoeuvres import RESERVED_NAMES
    from jsbsim_mxs.training import config

    names = {o.name for o in opts.OPTIONS}
    assert names == RESERVED_NAMES
    assert set(config._SCHEMA["env"]) == {o.name for o in opts.OPTIONS if o.config}
    assert {k: d for k, (d, _) in config._SCHEMA["env"].items()} == {
        o.name: o.default for o in opts.OPTIONS if o.config}
    params = inspect.signature(MXSEnv.__init__).parameters
    for o in opts.OPTIONS:
        if o.name != "six_dof":  # chooses the env class (MXS6-v0), not a keyword of it
            assert o.name in params, o.name
            if o.name != "manoeuvre" and o.default not in ({}, ()):  # env: descent by default
                assert params[o.name].default == o.default, o.name
    assert set(robustness.UNCERTAINTY_KEYS) | set(robustness.NOISE_KEYS) | {
        "wind", "wind_randomisation"} == set(opts.LADDER_KEYS)
    # The manual's table is the declaration's own.
    assert opts.markdown_table() in (DOCS / "OPTIONS.md").read_text(encoding="utf-8")


def test_config_takes_and_writes_the_uncertainty_options():
    from jsbsim_mxs.training.config import ConfigError, load_preset

    cfg = load_preset("E").with_overrides({"env.airframe": {"mass": 1.1},
                                           "env.latency": [0, 2], "env.sensor_noise": 1.0})
    text = cfg.to_toml()
    assert "latency = [0, 2]" in text and "sensor_noise = 1.0" in text
    env = cfg.make_env()
    assert env.unwrapped.latency_range == (0, 2)
    assert "latency" not in load_preset("E").to_toml()  # nominal configs are as they were
    with pytest.raises(ConfigError, match=r"env.latency must be an integer in 0..10"):
        load_preset("E").with_overrides({"env.latency": 11})


def test_ladder_has_every_factor_and_outdoor():
    from jsbsim_mxs.evaluation import robustness

    names = [lv.name for lv in robustness.DEFAULT_LADDER]
    assert len(names) >= 20 and names[-1] == "outdoor"
    for want in ("mass +10%", "CG 1 cm forward", "CG 1 cm aft", "aerodynamics -15%",
                 "aerodynamics +15%", "latency 1 period", "latency 2 periods",
                 "sensors typical", "sensors 2x typical"):
        assert want in names
    outdoor = robustness.load_levels("outdoor")
    assert [lv.name for lv in outdoor] == ["calm", "turbulence light", "turbulence moderate",
                                           "outdoor"]
    kwargs = robustness.level_env_kwargs({"manoeuvre": "climb", "latency": 2, "wind": {}},
                                         robustness.DEFAULT_LADDER[-1])
    assert kwargs == {"manoeuvre": "climb", "airspeed_noise": 0.0, "alpha_noise": 0.0,
                      "gamma_noise": 0.0, "condition": "outdoor"}


def test_ladder_file_errors_name_the_level(tmp_path):
    from jsbsim_mxs.evaluation import robustness

    bad = tmp_path / "ladder.toml"
    bad.write_text('[[level]]\nname = "heavy"\nairframe = { mass = 9.0 }\n')
    with pytest.raises(robustness.LadderError, match=r"level 'heavy': airframe.*mass"):
        robustness.load_levels(bad)


def test_parse_airframe_round_trips():
    a = Airframe(mass=1.05, cg_x=-0.002)
    assert parse_airframe(a.to_spec(), "x") == a and Airframe().point_masses(1.2, 0.09) == (
        0.0, 0.0, 0.0)


def test_gym_make_takes_the_options():
    env = gym.make("jsbsim_mxs/Climb-v0", condition="outdoor")
    _, info = env.reset(seed=0)
    assert info["airframe"] and 0 <= info["latency"] <= 2


def test_a_run_trained_outdoors_exports(tmp_path):
    # The layout check flies the true state: the run's sensor errors and latency stay out of it.
    from jsbsim_mxs.cli import main

    run, out = tmp_path / "run", tmp_path / "exported"
    assert main(["train", "--preset", "E-robust", "--steps", "2048", "--seed", "1", "--out",
                 str(run), "--no-progress", "--no-eval"]) == 0
    assert main(["export", str(run), "--out", str(out), "--format", "npz"]) == 0
    assert (out / "policy.npz").is_file()


def test_the_robust_bar_names_each_level_short_of_it():
    from jsbsim_mxs.evaluation import robustness

    def level(name, rate):
        return {"name": name, "manoeuvres": {"climb": {"success_rate": rate}}}

    result = {"manoeuvres": ["climb"], "levels": [
        level("calm", 1.0), level("turbulence light", 0.9), level("turbulence moderate", 0.76),
        level("outdoor", 0.66)]}
    assert robustness.bar_misses(result) == {
        "climb": ["turbulence moderate 76% < 80%", "outdoor 66% < 80%"]}
    result["levels"][2] = level("turbulence moderate", 0.8)
    result["levels"][3] = level("outdoor", 0.8)
    assert robustness.bar_misses(result) == {"climb": []}
    with pytest.raises(robustness.LadderError, match="no level 'outdoor'"):
        robustness.bar_misses({"manoeuvres": ["climb"], "levels": result["levels"][:3]})


def test_six_dof_sensor_errors_follow_its_own_layout():
    """MXS6-v0 observes beta as well: its sensor errors are drawn for its own elements (they
    were once drawn for MXS-v0's layout, and a 6-DoF flight with air data and noise failed)."""
    from jsbsim_mxs.envs.env6 import MXS6Env

    env = MXS6Env("roll", air_data=True, sensor_noise=1.0, sensor_bias=1.0,
                  observe_elevator=True)
    names = env.observation_names
    assert len(env._sensor_sigma) == len(env._bias_sigma) == len(names) == 17
    sigma = dict(zip(names, env._sensor_sigma, strict=True))
    assert sigma["airspeed"] > 0 and sigma["alpha"] > 0 and sigma["elevator"] == 0
    obs, info = env.reset(seed=0)
    for _ in range(20):
        obs, *_, info = env.step(np.zeros(4, np.float32))
        assert env.observation_space.contains(obs)
    assert obs[-1] == pytest.approx(info["elevator"], abs=1e-7)  # the elevator stays exact


def test_six_dof_sensor_noise_is_on_every_step_with_the_stated_sigma():
    """MXS6-v0's steps report what the sensors see, not only its first observation (it once
    added the error at the reset alone)."""
    from jsbsim_mxs.envs.env6 import MXS6Env

    true, noisy = MXS6Env("roll"), MXS6Env("roll", sensor_noise=1.0)
    rate = [i for i, n in enumerate(noisy.observation_names) if opts.SENSOR_GROUP[n] == "rate"]
    diffs = []
    for seed in range(3):
        true.reset(seed=seed)
        noisy.reset(seed=seed)
        for _ in range(100):
            a = true.step(np.zeros(4, np.float32))[0]
            b = noisy.step(np.zeros(4, np.float32))[0]
            diffs.append((b - a)[rate])
    sample = np.ravel(diffs)
    assert np.std(sample) == pytest.approx(opts.SENSOR_TYPICAL["rate"][0], rel=0.08)
