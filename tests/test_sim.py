"""The JSBSim wrapper: resets, attitude, continuity through the vertical, NaN, determinism, trim."""

from __future__ import annotations

import math

import numpy as np
import pytest

from jsbsim_mxs.aero.model import ReferenceModel, published_start
from jsbsim_mxs.flight.sim import STATE_NAMES, Simulator, Start, is_finite
from jsbsim_mxs.flight.trim import TrimError, find_trim

G = 9.80665
PUBLISHED_ALPHA_DEG = 2.0575192094723063
PUBLISHED_ELEVATOR_DEG = -3.8954256604237965


def _published(fits) -> Start:
    s0 = published_start(fits)
    trim = fits.published_trim(15.0)
    return Start(u=s0[2], w=s0[3], theta=s0[4], q=s0[5],
                 elevator=math.radians(trim.elevator_deg), throttle=trim.throttle)


STARTS = [
    Start(15.0, 0.5, 0.03),
    Start(12.0, -3.0, -0.4, q=0.7, elevator=0.1, throttle=0.5),
    Start(-10.0, 3.0, 2.5, q=1.0),             # tail first, pitched past the vertical
    Start(5.0, -8.0, -2.9, q=-3.0, throttle=1.0),
    Start(14.99, 0.54, math.radians(89.9)),
    Start(3.0, 20.0, math.radians(120.0), q=-5.0),
]


@pytest.mark.parametrize("start", STARTS)
def test_reset_state(sim, start):
    s = np.asarray(sim.reset(start), dtype=float)
    assert s.shape == (len(STATE_NAMES),) == (13,)
    np.testing.assert_allclose(s[0:3], 0.0, rtol=0, atol=1e-9)        # x, y, z
    np.testing.assert_allclose(s[3:6], [start.u, 0.0, start.w], rtol=0, atol=1e-9)
    np.testing.assert_allclose(s[10:13], [0.0, start.q, 0.0], rtol=0, atol=1e-9)
    quat = s[6:10]
    assert np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-12)
    half = 0.5 * start.theta
    np.testing.assert_allclose(quat, [0.0, math.sin(half), 0.0, math.cos(half)], rtol=0,
                               atol=1e-9)
    assert sim.pitch == pytest.approx(start.theta, abs=1e-9)
    assert sim.alpha == pytest.approx(math.atan2(start.w, start.u), abs=1e-9)
    assert sim.airspeed == pytest.approx(math.hypot(start.u, start.w), abs=1e-9)


def test_reset_does_not_remember_the_previous_start(sim):
    a = np.asarray(sim.reset(STARTS[3]))
    sim.set_controls(0.3, 1.0)
    for _ in range(50):
        sim.step()
    b = np.asarray(sim.reset(STARTS[0]))
    np.testing.assert_allclose(b[3:6], [STARTS[0].u, 0.0, STARTS[0].w], atol=1e-9)
    assert sim.time == 0.0
    assert not np.allclose(a, b)


def test_pitch_is_continuous_through_the_vertical(fits, sim):
    sim.reset(_published(fits))
    sim.set_controls(math.radians(30.0), 1.0)  # full up (positive) elevator, full throttle
    pitch, quats = [sim.pitch_unwrapped], []
    for _ in range(150):
        s = np.asarray(sim.step())
        assert is_finite(s)
        pitch.append(sim.pitch_unwrapped)
        quats.append(s[6:10])
        # JSBSim's own Euler pitch (limited to +-90 deg) has the same sine.
        assert math.sin(sim.pitch_unwrapped) == pytest.approx(
            math.sin(sim.fdm["attitude/theta-rad"]), abs=1e-9)
        assert -math.pi < sim.pitch <= math.pi
    pitch = np.degrees(pitch)
    jumps = np.abs(np.diff(pitch))
    print(f"\npull-up: pitch {pitch[0]:.2f}° -> {pitch[-1]:.1f}° in 1.5 s, "
          f"largest step {jumps.max():.2f}°")
    assert pitch.max() > 90.0
    assert np.argmax(pitch > 90.0) > 1  # it got there by pitching, not by a jump
    assert jumps.max() < 5.0
    quats = np.array(quats)
    np.testing.assert_allclose(np.linalg.norm(quats, axis=1), 1.0, atol=1e-12)
    assert np.max(np.linalg.norm(np.diff(quats, axis=0), axis=1)) < math.radians(5.0)


@pytest.mark.parametrize("start", STARTS)
def test_accelerations_are_forces_plus_gravity(sim, start):
    # Gravity is excluded from sim.forces(); the body accelerations must add exactly g0 on a
    # flat earth: u' = X/m - q w - g sin(theta), w' = Z/m + q u + g cos(theta), q' = M/Iyy.
    s = sim.reset(start)
    u, w, q = s[3], s[5], s[11]
    x_force, z_force, moment = sim.forces()
    udot, wdot, qdot = sim.accelerations()
    m, iyy = 1.221, 0.09
    th = start.theta
    assert udot == pytest.approx(x_force / m - q * w - G * math.sin(th), abs=1e-5)
    assert wdot == pytest.approx(z_force / m + q * u + G * math.cos(th), abs=1e-5)
    # JSBSim's KG*M2 conversion is 0.01% off exact.
    assert qdot == pytest.approx(moment / iyy, rel=1e-3, abs=1e-9)


def test_gravity_only_fall(sim):
    # At rest, with the throttle that makes T(tau, 0) = 0, nothing but gravity acts at first
    # (the tabulated thrust, throttle step 0.025, is within 11.576 * 0.025**2 / 8 < 1e-3 N of 0).
    a, b, c = 11.576, 13.490, -4.1090
    tau = (-b + math.sqrt(b * b - 4 * a * c)) / (2 * a)
    theta = 0.3
    sim.reset(Start(0.0, 0.0, theta, throttle=tau))
    x_force, z_force, moment = sim.forces()
    assert abs(x_force) < 1e-3
    assert abs(z_force) < 1e-9 and abs(moment) < 1e-9
    udot, wdot, qdot = sim.accelerations()
    assert udot - x_force / 1.221 == pytest.approx(-G * math.sin(theta), abs=1e-5)
    assert wdot == pytest.approx(G * math.cos(theta), abs=1e-5)
    assert qdot == pytest.approx(0.0, abs=1e-9)


def test_nan_control_makes_state_non_finite_without_crashing(sim):
    assert is_finite(sim.reset(STARTS[0]))
    sim.set_controls(float("nan"), 0.5)
    s = None
    for _ in range(3):
        s = sim.step()
    assert not is_finite(s)
    assert not is_finite(sim.state())
    assert is_finite(np.zeros(13))
    # A reset recovers the aircraft.
    s = sim.reset(STARTS[0])
    for _ in range(5):
        s = sim.step()
    assert is_finite(s)


def _fly(sim: Simulator, start: Start, steps: int = 200) -> np.ndarray:
    sim.reload()
    out = [sim.reset(start)]
    for i in range(steps):
        sim.set_controls(start.elevator + 0.2 * math.sin(0.05 * i), 0.3 + 0.5 * (i % 40 < 20))
        out.append(sim.step())
    return np.array(out)


def test_same_start_is_bit_identical_after_reload(fits):
    sim = Simulator()
    start = Start(13.0, 1.5, 0.2, q=0.3, elevator=-0.05, throttle=0.4)
    first = _fly(sim, start)
    sim.reset(STARTS[3])  # something else in between
    for _ in range(30):
        sim.step()
    second = _fly(sim, start)
    assert np.all(np.isfinite(first))
    assert np.ptp(first[:, 0]) > 10.0  # it flew
    np.testing.assert_array_equal(first, second)


@pytest.fixture(scope="module")
def trim15(sim):
    return find_trim(sim, 15.0)


def test_trim_15(trim15):
    t = trim15
    print(f"\ntrim 15 m/s: alpha {math.degrees(t.alpha):.6f}°, elevator "
          f"{math.degrees(t.elevator):.4f}°, throttle {t.throttle:.5f}, residual "
          f"{t.residual:.2g}, {t.iterations} iterations")
    assert t.airspeed == 15.0
    assert t.residual < 1e-6
    assert math.degrees(t.alpha) == pytest.approx(PUBLISHED_ALPHA_DEG, abs=0.01)
    # The published elevator was trimmed with the earlier -0.5 deg tail setting (MODEL.md).
    assert abs(math.degrees(t.elevator) - PUBLISHED_ELEVATOR_DEG) > 0.1
    assert 0.0 <= t.throttle <= 1.0


def test_trim_15_balances_the_reference_model(fits, trim15):
    # The JSBSim trim is a trim of the model itself: the reference forces balance gravity there,
    # unlike at the published point, which leaves about +0.11 N m.
    model = ReferenceModel(fits)
    t = trim15
    weight = model.mass * G

    def residual(alpha: float, eta: float, tau: float) -> tuple[float, float, float]:
        e = model.effects(15 * math.cos(alpha), 15 * math.sin(alpha), 0.0, eta, tau)
        return (float(e["fx_body_n"]) - weight * math.sin(alpha),
                float(e["fz_body_n"]) + weight * math.cos(alpha), float(e["my_cg_nm"]))

    fx, fz, my = residual(t.alpha, t.elevator, t.throttle)
    p = fits.published_trim(15.0)
    _, _, my_published = residual(math.radians(p.alpha_deg), math.radians(p.elevator_deg),
                                  p.throttle)
    print(f"\nreference residual at the JSBSim trim: X {fx:.2g} N, Z {fz:.2g} N, M {my:.2g} N m "
          f"(published point: M {my_published:.3f} N m)")
    assert abs(fx) < 0.01 and abs(fz) < 0.01
    assert abs(my) < 1e-3
    assert my_published == pytest.approx(0.11, abs=0.02)


def test_trim_start_holds_level_flight(sim, trim15):
    s0 = np.asarray(sim.reset(trim15.start()))
    sim.set_controls(trim15.elevator, trim15.throttle)
    for _ in range(100):
        s = np.asarray(sim.step())
    assert is_finite(s)
    assert abs(s[2]) < 0.01                     # altitude held to 1 cm over 1 s
    assert abs(sim.pitch - trim15.alpha) < math.radians(0.01)
    np.testing.assert_allclose(s[3:6], s0[3:6], atol=1e-3)


@pytest.mark.parametrize("airspeed", [10.0, 25.0])
def test_trim_converges(sim, airspeed):
    t = find_trim(sim, airspeed)
    print(f"\ntrim {airspeed:g} m/s: alpha {math.degrees(t.alpha):.4f}°, elevator "
          f"{math.degrees(t.elevator):.4f}°, throttle {t.throttle:.5f}, residual {t.residual:.2g}")
    assert t.residual < 1e-6
    assert 0.0 <= t.throttle <= 1.0
    assert abs(t.elevator) <= math.radians(30.0)
    s = sim.reset(t.start())
    assert math.hypot(s[3], s[5]) == pytest.approx(airspeed, abs=1e-9)
    assert np.max(np.abs(sim.accelerations())) < 1e-6


def test_trim_out_of_range_raises(sim):
    with pytest.raises(TrimError):
        find_trim(sim, 5.0)


def test_longitudinal_build_flies_the_6dof_file_bit_for_bit(tmp_path):
    """MXS-v0's Simulator loads mxs2_longitudinal.xml; without it, mxs2.xml with the lateral
    aerodynamics off. The two fly the same bits in outdoor conditions (turbulence, steady wind,
    an uncertain airframe, latency and sensor errors) under random actions, over resets."""
    import shutil

    import gymnasium as gym

    from jsbsim_mxs.envs.options import CONDITIONS
    from jsbsim_mxs.paths import AIRCRAFT, LONGITUDINAL_BUILD, jsbsim_root

    shutil.copytree(jsbsim_root() / "aircraft", tmp_path / "aircraft")
    (tmp_path / "aircraft" / AIRCRAFT / f"{AIRCRAFT}{LONGITUDINAL_BUILD}.xml").unlink()

    def fly(root) -> np.ndarray:
        env = gym.make("jsbsim_mxs:jsbsim_mxs/MXS-v0", **CONDITIONS["outdoor"]).unwrapped
        if root is not None:
            env.sim = Simulator(root)
        assert env.sim.has_lateral == (root is not None)
        rng = np.random.default_rng(1)
        out = [env.reset(seed=5)[0]]
        for _ in range(3):
            done = False
            while not done:
                obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
                out += [obs, np.array([r, info["alpha"], info["pitch"]], np.float32)]
                done = term or trunc
            out.append(env.reset()[0])
        return np.concatenate([np.ravel(o) for o in out])

    longitudinal, six_dof = fly(None), fly(tmp_path)
    assert longitudinal.size > 300
    assert np.array_equal(longitudinal, six_dof, equal_nan=True)
    assert Simulator(tmp_path, six_dof=True).has_lateral
