"""The spin study's flights (jsbsim_mxs.flight.spin): the model spins, full up-elevator tumbles
it, and the fin/wing-body split variant keeps the sideslip derivatives; the spin_recovery
manoeuvre and the open-loop standard recovery from the developed spin (docs/LATERAL.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.aero.lateral import LateralModel, LateralParams
from jsbsim_mxs.envs.env import MXSEnv
from jsbsim_mxs.envs.env6 import MXS6Env
from jsbsim_mxs.flight.demonstrators import DEMONSTRATORS, standard_recovery_controller
from jsbsim_mxs.flight.sim import Simulator
from jsbsim_mxs.flight.spin import (
    FULL_RUDDER,
    SpinInputs,
    fly_spin,
    spin_starts,
    split_fits_text,
    standard_recovery,
)
from jsbsim_mxs.manoeuvres import ManoeuvreError, StepState, make_manoeuvre
from jsbsim_mxs.paths import aircraft_dir


@pytest.fixture(scope="module")
def sim6() -> Simulator:
    return Simulator(six_dof=True)


def test_pro_spin_inputs_with_aileron_give_a_developed_spin(fits, sim6) -> None:
    stall = math.degrees(fits.wing_lift.alpha_pos_stall_rad)
    r = fly_spin(sim6, SpinInputs(elevator=0.2, aileron=1.0), stall)
    print(f"\nspin: alpha {r.alpha_deg:.1f} deg, {r.turns_per_s:.2f} turn/s, descent "
          f"{r.descent_mps:.2f} m/s, {r.height_per_turn_m:.1f} m per turn, |w| {r.rate_dps:.0f} "
          f"deg/s")
    assert r.spins and r.kind == "moderate"
    assert 40.0 < r.alpha_deg < 60.0 and 0.4 < r.turns_per_s < 0.7
    assert 15.0 < r.alpha_std_deg < 25.0  # an oscillatory spin: alpha swings 17..75 deg
    assert 6.0 < r.descent_mps < 9.0 and abs(r.airspeed_mps - r.descent_mps) < 1.0
    assert r.outside_tunnel == 1.0  # all of it beyond the tunnel's alpha
    # Mirror symmetry: the left spin is the right one mirrored.
    left = fly_spin(sim6, SpinInputs(elevator=0.2, aileron=1.0, direction=-1), stall)
    assert left.turns_per_s == pytest.approx(r.turns_per_s, rel=1e-3)
    assert left.alpha_deg == pytest.approx(r.alpha_deg, rel=1e-3)


def test_full_up_elevator_tumbles_instead(fits, sim6) -> None:
    stall = math.degrees(fits.wing_lift.alpha_pos_stall_rad)
    r = fly_spin(sim6, SpinInputs(elevator=1.0), stall)
    q = r.trace[:, 7]
    print(f"\nfull up-elevator: alpha {r.alpha_range_deg[0]:.0f}..{r.alpha_range_deg[1]:.0f} "
          f"deg, mean pitch rate {np.mean(q):.1f} rad/s")
    assert not r.spins
    assert r.alpha_range_deg[0] < -170 and r.alpha_range_deg[1] > 170  # round and round
    assert np.mean(q) > 5.0


@pytest.mark.parametrize("factor", [0.75, 1.25])
def test_split_variant_keeps_the_sideslip_derivatives(fits, tmp_path, factor) -> None:
    path = tmp_path / "mxs2_fits.toml"
    path.write_text(split_fits_text((aircraft_dir() / "mxs2_fits.toml").read_text(), factor))
    variant = load_fits(path)
    base, other = LateralModel(fits), LateralModel(variant)
    assert (LateralParams.from_fits(variant).fin_slope
            == pytest.approx(factor * base.p.fin_slope, rel=1e-12))
    beta = math.radians(0.5)
    for mine, theirs in zip(base.coefficients(0.0, beta, 0.0, 0.0, 15.0),
                            other.coefficients(0.0, beta, 0.0, 0.0, 15.0), strict=True):
        assert float(theirs) == pytest.approx(float(mine), rel=2e-3)
    # ... but not the yaw damping: the fin's share of it scales.
    r_base = base.linear_rate_derivatives(0.0)["cnr"]
    r_other = other.linear_rate_derivatives(0.0)["cnr"]
    assert abs(r_other / r_base - 1.0) > 0.15


# --- spin_recovery -----------------------------------------------------------------------------
def _state(**kw: float) -> StepState:
    base = {"x": 0.0, "z": 10.0, "u": 15.0, "w": 0.5, "theta": 0.0, "q": 0.0, "speed": 15.0,
            "n": 1}
    return StepState(**{**base, **kw})


def test_spin_recovery_pays_the_progress_towards_level_flight() -> None:
    m = make_manoeuvre("spin_recovery")
    m.reset()
    spin = _state(phi=2.0, pitch_euler=-1.0, p=3.0, q=1.0, r=2.0, airspeed=7.0)
    half = _state(phi=0.5, pitch_euler=-0.3, p=1.0, airspeed=12.0)
    # D = mean(min(|omega|/pi, 1), min(max|angle| / (pi/2), 1), min(excess / 5, 1))
    d_spin = (1.0 + 1.0 + 2.0 / 5.0) / 3.0
    d_half = (1.0 / math.pi + 0.5 / (math.pi / 2) + 0.0) / 3.0
    assert m.distance(spin) == pytest.approx(d_spin) and m.distance(half) == pytest.approx(d_half)
    assert m.step(spin).reward == 0.0  # nothing before the first step
    assert m.step(half).reward == pytest.approx(50.0 * (d_spin - d_half))
    # Going back takes it back: the sum over a path is w_level (D_first - D_last).
    assert m.step(spin).reward == pytest.approx(-50.0 * (d_spin - d_half))
    total = sum(m.step(x).reward for x in (half, spin, half))
    assert total == pytest.approx(50.0 * (d_spin - d_half))


def test_spin_recovery_rewards_level_flight_held_and_fails_below_the_floor() -> None:
    m = make_manoeuvre("spin_recovery")
    m.reset()
    for _ in range(19):
        out = m.step(_state(phi=0.1, pitch_euler=-0.2, p=0.3))
        assert not out.terminated and out.reward == 0.0
    out = m.step(_state(phi=0.1, pitch_euler=-0.2, p=0.3))
    assert out.terminated and out.success and out.reason == "recovered"
    assert out.reward == pytest.approx(100.0 + 100.0 * (1.0 - 10.0 / 60.0))
    m.reset()  # a level step broken by a banked one starts the count again
    for phi in (0.0,) * 19 + (0.5,) + (0.0,) * 19:
        assert not m.step(_state(phi=phi)).terminated
    out = m.step(_state(z=60.5))
    assert out.terminated and not out.success and out.reward == -100.0 and out.reason == "floor"
    with pytest.raises(ManoeuvreError, match="airspeed_range"):
        make_manoeuvre("spin_recovery", airspeed_range=(20.0, 10.0))


def test_standard_recovery_baseline_recovers_from_the_developed_spin() -> None:
    env = MXS6Env(manoeuvre="spin_recovery")
    starts = spin_starts(3, seed=1)
    assert {math.copysign(1.0, s["r"]) for s in starts} == {-1.0, 1.0}  # both directions
    for k, st in enumerate(starts):
        _, info = env.reset(seed=k, options={"state": st})
        assert abs(info["alpha"]) > math.radians(15.0)  # in the spin, past the stall
        t, done = 0.0, False
        while not done:
            action = standard_recovery(t, math.copysign(1.0, st["r"]), info["elevator"])
            _, reward, terminated, truncated, info = env.step(action)
            t, done = t + 0.01, terminated or truncated
        lost = env.sim.state()[2]
        print(f"\nstart {k}: {info['end_reason']} after {t:.2f} s, {lost:.1f} m lost")
        assert info["success"] and info["end_reason"] == "recovered"
        assert 8.0 < lost < 60.0 and reward > 100.0


def test_spin_start_draws_the_developed_spin_by_seed() -> None:
    env = MXS6Env(manoeuvre="spin_recovery", start="spin")
    env.reset(seed=4)
    s_a = env.sim.state()
    env.reset(seed=4)
    assert env.sim.state() == s_a  # same seed, same start
    alphas = []
    for seed in range(6):
        _, info = env.reset(seed=seed)
        alphas.append(math.degrees(info["alpha"]))
        assert abs(env.sim.state()[12]) > 1.0  # turning: the spin's yaw rate
    assert min(alphas) > 15.0 and max(alphas) - min(alphas) > 5.0  # past the stall, varied
    with pytest.raises(ValueError, match="start 'spin' needs the lateral axes"):
        MXSEnv(manoeuvre="climb", start="spin")


def test_spin_lead_flies_the_standard_recovery_first_and_only_in_training() -> None:
    # With spin_lead the episode's first tau ~ U(0, L) s (to the first level step at most) are
    # the standard recovery, flown from the spin start the same seed draws without it.
    lead = MXS6Env(manoeuvre="spin_recovery", start="spin", spin_lead=6.0, level_deg=20.0)
    plain = MXS6Env(manoeuvre="spin_recovery", start="spin", level_deg=20.0)
    steps, early = [], 0
    for seed in range(6):
        obs, info = lead.reset(seed=seed)
        n = info["lead_steps"]
        steps.append(n)
        assert 0 <= n <= 600 and info["steps"] == n and not info["success"]
        held = info["terms"].get("held", 0.0)
        assert held in (0.0, 1.0)  # a lead stops at its first level step
        early += held == 1.0
        plain.reset(seed=seed)
        direction = math.copysign(1.0, plain.sim.state()[12])
        for k in range(n):
            pobs, *_ = plain.step(standard_recovery(k * 0.01, direction, plain._elevator))
        assert n == 0 or np.array_equal(obs, pobs)
        assert lead.sim.state() == plain.sim.state()
        nxt = lead.step(np.zeros(4, np.float32))[0]  # the policy's first step, from there
        assert np.array_equal(nxt, plain.step(np.zeros(4, np.float32))[0])
    assert len(set(steps)) >= 4 and early >= 1  # drawn per episode; some stopped at level
    # Same seed, same lead; a given start state flies none; without a spin start it is refused.
    assert lead.reset(seed=1)[1]["lead_steps"] == steps[1]
    assert "lead_steps" not in lead.reset(seed=1, options={"state": spin_starts(1, 0)[0]})[1]
    with pytest.raises(ValueError, match="spin_lead 1 needs start 'spin'"):
        MXS6Env(manoeuvre="roll", spin_lead=1.0)
    with pytest.raises(ValueError, match=r"spin_lead must be a number in 0\.\.6"):
        MXS6Env(manoeuvre="spin_recovery", start="spin", spin_lead=7.0)
    # A run trains with it and is flown (evaluated, exported, ...) without it.
    from jsbsim_mxs.training.config import load_preset

    cfg = load_preset("roll-recipe").with_overrides({
        "env.manoeuvre": "spin_recovery", "env.start": "spin", "env.spin_lead": 1.5})
    assert cfg.env_kwargs(training=True)["spin_lead"] == 1.5
    assert "spin_lead" not in cfg.env_kwargs() and cfg.make_env().spin_lead == 0.0



def test_the_standard_recovery_controller_takes_other_timings() -> None:
    env = MXS6Env(manoeuvre="spin_recovery", start="spin")
    timing = {"forward_deg": -8.0, "opposite_s": 0.5, "pull_deg": 1.0, "pull_s": 1.0}
    _, info = env.reset(seed=2)
    direction = math.copysign(1.0, env.sim.state()[12])
    act = standard_recovery_controller(env, **timing)
    pulled = None
    for k in range(160):  # across both switches: 0.5 s, then 1.5 s
        if k == 140:
            pulled = info["elevator"]
        a = act(info)
        assert np.array_equal(a, standard_recovery(k * 0.01, direction, info["elevator"],
                                                   **timing)), k
        _, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            break
    assert k == 159 and pulled == pytest.approx(math.radians(1.0))  # the pull, nose-up


def test_the_powered_recovery_stops_the_rotation_then_pulls_out_at_full_power() -> None:
    # Its phases as its docstring states them, and on these starts it loses less height than
    # the standard recovery (docs/LATERAL.md: 11.65 against 14.82 m in the median of seed 1's).
    env = MXS6Env(manoeuvre="spin_recovery")
    saved = 0.0
    for k, start in enumerate(spin_starts(3, 1)):
        lost = {}
        for name in ("standard_recovery", "powered_recovery"):
            _, info = env.reset(seed=1 + k, options={"state": start})
            direction = math.copysign(1.0, env.sim.state()[12])
            act, phases, alphas = DEMONSTRATORS[name].start(env), [], []
            done = False
            while not done:
                yaw_rate, a = env.sim.state()[12], act(info)
                if name == "powered_recovery":
                    stopping = a[1] == 0.0 and a[3] == pytest.approx(direction * FULL_RUDDER)
                    pulling = a[1] == 1.0 and a[3] == 0.0
                    phases.append("stop" if stopping else "pull" if pulling else "level")
                    if pulling:
                        alphas.append(math.degrees(env.sim.alpha))
                    if len(phases) > 1 and phases[-1] != phases[-2]:  # the switch's reason
                        assert (abs(yaw_rate) < 1.0 or len(phases) > 100) if phases[-1] == "pull" \
                            else env.sim.fdm["attitude/theta-rad"] > math.radians(-5.0)
                _, _, terminated, truncated, info = env.step(a)
                done = terminated or truncated
            assert info["success"], (name, k)
            lost[name] = info["terms"]["lost"]
        order = [p for i, p in enumerate(phases) if i == 0 or p != phases[i - 1]]
        assert order == ["stop", "pull", "level"], order
        assert 20 <= phases.count("stop") <= 101  # 0.2-1.0 s of it
        assert abs(np.median(alphas[len(alphas) // 2:]) - 12.0) < 2.0  # held near 12 deg
        assert lost["powered_recovery"] < lost["standard_recovery"], lost
        saved += lost["standard_recovery"] - lost["powered_recovery"]
    assert saved > 5.0  # 8.4 m over these three
