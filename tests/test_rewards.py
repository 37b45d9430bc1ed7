"""Rewards and end conditions, checked against values worked out by hand from docs/MANOEUVRES.md."""

from __future__ import annotations

import math

import pytest

from jsbsim_mxs.envs.rewards import (
    MANOEUVRE_PARAMS,
    MANOEUVRES,
    Climb,
    Descent,
    Hover,
    StepState,
    Turnaround,
    make_manoeuvre,
)


def st(x=5.0, z=0.0, u=15.0, w=0.5, theta=0.03, q=0.0, speed=15.0, n=1) -> StepState:
    return StepState(x=x, z=z, u=u, w=w, theta=theta, q=q, speed=speed, n=n)


# ---------------------------------------------------------------- descent


def test_descent_mid_episode_pays_nothing():
    out = Descent().step(st(x=12.0, z=2.0))
    assert (out.reward, out.terminated, out.reason) == (0.0, False, None)


def test_descent_end_uses_z_max_from_earlier_steps():
    d = Descent(w_theta=0.5)
    assert not d.step(st(x=10.0, z=6.0)).terminated
    assert not d.step(st(x=20.0, z=5.0)).terminated
    out = d.step(st(x=31.0, z=4.0, theta=0.1, speed=16.0))
    expected = (1 - 0.5 * 0.1) * 4.0 / ((16.0**2 / 15.0**2) * (1 + 1.0 * (6.0 - 4.0)))
    assert out.terminated and out.reason == "x_lim"
    assert out.reward == pytest.approx(expected, rel=1e-12)
    assert out.terms["z_max"] == 6.0
    assert out.terms["k"] == pytest.approx(256.0 / 225.0, rel=1e-12)


def test_descent_reset_clears_z_max():
    d = Descent()
    d.step(st(x=10.0, z=6.0))
    d.reset()
    out = d.step(st(x=31.0, z=4.0, speed=15.0))
    assert out.reward == pytest.approx(4.0 / (1.0 * (1 + 1.0 * (4.0 - 4.0))), rel=1e-12)


def test_descent_z_max_starts_at_zero_and_includes_current_step():
    # Climbing above the start on the only step: z_max is the start's 0, not -2.
    out = Descent(w_climb=2.0).step(st(x=31.0, z=-2.0, speed=15.0))
    assert out.reward == pytest.approx(-2.0 / (1.0 * (1 + 2.0 * (0.0 - -2.0))), rel=1e-12)
    assert out.terms["z_max"] == 0.0


def test_descent_waypoint_term_mid_episode():
    d = Descent(x_lim=45.0, w_wp=0.15, waypoints=((10.0, -2.0), (30.0, 5.0)))
    # (10, -2) is passed; (30, 5) is 18 m ahead and 4 m down.
    out = d.step(st(x=12.0, z=1.0))
    expected = 0.15 * 1.0 / ((18.0**2 + 4.0**2) ** 0.5 + 0.01)
    assert not out.terminated
    assert out.reward == pytest.approx(expected, rel=1e-12)
    assert out.terms["waypoint"] == out.reward


def test_descent_waypoint_counts_when_level_with_it():
    d = Descent(x_lim=45.0, w_wp=0.15, waypoints=[[10.0, -2.0], [30.0, 5.0]])
    out = d.step(st(x=10.0, z=-2.0))
    expected = 0.15 / (0.0 + 0.01) + 0.15 / ((20.0**2 + 7.0**2) ** 0.5 + 0.01)
    assert out.reward == pytest.approx(expected, rel=1e-12)
    assert d.waypoints == ((10.0, -2.0), (30.0, 5.0))


def test_descent_waypoint_term_added_on_final_step():
    d = Descent(w_wp=0.1, waypoints=((40.0, 0.0),))
    out = d.step(st(x=31.0, z=3.0, speed=15.0))
    end = 3.0 / (1.0 * 1.0)
    wp = 0.1 / ((9.0**2 + 3.0**2) ** 0.5 + 0.01)
    assert out.reward == pytest.approx(end + wp, rel=1e-12)
    assert out.terms["end"] == pytest.approx(end, rel=1e-12)
    fail = Descent(w_wp=0.1, waypoints=((40.0, 0.0),)).step(st(x=-1.0, z=0.0))
    assert fail.reward == pytest.approx(-1000.0 + 0.1 / (41.0 + 0.01), rel=1e-12)


@pytest.mark.parametrize(
    ("state", "reason"),
    [
        (st(x=-0.01), "x_below_0"),
        (st(u=25.01), "u_above_u_lim"),
        (st(u=-0.01), "u_below_0"),
        (st(theta=math.radians(89.01)), "pitch_above_89"),
        # Unreachable with theta in (-pi, pi]; only reachable by a hand-made state.
        (st(theta=-5.0), "pitch_below_-270"),
    ],
)
def test_descent_failures(state, reason):
    out = Descent().step(state)
    assert (out.reward, out.terminated, out.reason) == (-1000.0, True, reason)


def test_descent_failure_limits_are_strict():
    d = Descent()
    assert not d.step(st(x=0.0, u=25.0)).terminated
    assert not d.step(st(u=0.0, theta=math.radians(89.0))).terminated


def test_descent_failure_order():
    d = Descent()
    assert d.step(st(x=-1.0, u=30.0, theta=1.6)).reason == "x_below_0"
    assert d.step(st(u=30.0, theta=1.6)).reason == "u_above_u_lim"
    assert d.step(st(u=-1.0, theta=1.6)).reason == "u_below_0"
    # Failures come before success.
    out = d.step(st(x=31.0, z=4.0, u=26.0))
    assert (out.reward, out.reason) == (-1000.0, "u_above_u_lim")


# ---------------------------------------------------------------- hover


@pytest.mark.parametrize(
    ("theta", "q", "u", "w"),
    [
        (math.radians(85.0), 0.01, 0.1, -0.1),
        (math.radians(95.0), -0.01, -0.1, 0.1),
        (math.pi / 2, 0.0, 0.0, 0.0),
    ],
)
def test_hover_reached_boundaries_inside(theta, q, u, w):
    out = Hover().step(st(z=3.0, theta=theta, q=q, u=u, w=w, n=7))
    assert (out.reward, out.terminated, out.reason) == (110.0 + 3.0, True, "hover_reached")


@pytest.mark.parametrize(
    ("theta", "q", "u", "w"),
    [
        (math.radians(84.99), 0.0, 0.0, 0.0),
        (math.radians(95.01), 0.0, 0.0, 0.0),
        (math.pi / 2, 0.0101, 0.0, 0.0),
        (math.pi / 2, 0.0, 0.1001, 0.0),
        (math.pi / 2, 0.0, 0.0, -0.1001),
    ],
)
def test_hover_just_outside_continues(theta, q, u, w):
    out = Hover().step(st(theta=theta, q=q, u=u, w=w, n=7))
    assert (out.reward, out.terminated, out.reason) == (0.0, False, None)


def test_hover_time_end():
    h = Hover()
    s = {"z": 2.0, "theta": 1.2, "q": -0.5, "u": 2.0, "w": -1.0}
    assert not h.step(st(n=249, **s)).terminated
    out = h.step(st(n=250, **s))
    expected = 100.0 / (1 + 0.5) / (1 + (math.pi / 2 - 1.2)) / (1 + 2.0) / (1 + 1.0)
    assert out.terminated and out.reason == "hover_time"
    assert out.reward == pytest.approx(expected, rel=1e-12)


def test_hover_reached_wins_on_last_step():
    out = Hover(hover_steps=10).step(st(z=-1.0, theta=math.pi / 2, q=0.0, u=0.0, w=0.0, n=10))
    assert (out.reward, out.reason) == (110.0 - 1.0, "hover_reached")


# ---------------------------------------------------------------- turnaround


def test_turnaround_reward_depends_on_n():
    t = Turnaround()
    assert t.step(st(x=-0.1, z=2.0, n=50)).reward == pytest.approx(1 + (100 / 50) / 3.0)
    assert t.step(st(x=-0.1, z=2.0, n=100)).reward == pytest.approx(1 + (100 / 100) / 3.0)
    out = Turnaround(w_climb=2.0).step(st(x=-0.1, z=-1.0, n=50))
    assert out.reward == pytest.approx(1 + (100 / 50) / (2.0 * (1 + 1.0)), rel=1e-12)
    assert out.terminated and out.reason == "turned_around"


def test_turnaround_continues_at_or_ahead_of_start():
    out = Turnaround().step(st(x=0.0, n=500))
    assert (out.reward, out.terminated, out.reason) == (0.0, False, None)


# ---------------------------------------------------------------- climb


def test_climb_x_lim_end():
    out = Climb(w_theta=0.5).step(st(x=31.0, z=-5.0, theta=0.2))
    assert out.terminated and out.reason == "x_lim"
    assert out.reward == pytest.approx(5.0 + 10 * (1 - 0.5 * 0.2), rel=1e-12)


def test_climb_x_lim_checked_before_low_speed():
    out = Climb().step(st(x=31.0, z=-3.0, u=5.0))
    assert (out.reward, out.reason) == (3.0 + 10.0, "x_lim")


def test_climb_low_speed_and_boundaries():
    c = Climb()
    out = c.step(st(x=10.0, u=6.99))
    assert (out.reward, out.terminated, out.reason) == (-100.0, True, "u_below_7")
    assert not c.step(st(x=30.0, u=7.0)).terminated


# ---------------------------------------------------------------- parameters and factory


@pytest.mark.parametrize(
    ("build", "param"),
    [
        (lambda: Descent(x_lim=0.0), "x_lim"),
        (lambda: Descent(u_lim=-1.0), "u_lim"),
        (lambda: Descent(w_climb=math.nan), "w_climb"),
        (lambda: Descent(w_climb=-0.5), "w_climb"),
        (lambda: Descent(w_theta=math.inf), "w_theta"),
        (lambda: Descent(w_wp="0.1"), "w_wp"),
        (lambda: Descent(v0=0.0), "v0"),
        (lambda: Descent(waypoints=((1.0,),)), "waypoints"),
        (lambda: Descent(waypoints="ab"), "waypoints"),
        (lambda: Descent(waypoints=((1.0, math.inf),)), "waypoints"),
        (lambda: Hover(hover_steps=0), "hover_steps"),
        (lambda: Hover(hover_steps=2.5), "hover_steps"),
        (lambda: Turnaround(w_climb=0.0), "w_climb"),
        (lambda: Climb(x_lim=math.inf), "x_lim"),
        (lambda: Climb(w_theta=None), "w_theta"),
    ],
)
def test_bad_parameters_raise(build, param):
    with pytest.raises(ValueError, match=param):
        build()


def test_make_manoeuvre_builds_each():
    assert MANOEUVRES == ("descent", "hover", "turnaround", "climb")
    for name in MANOEUVRES:
        assert make_manoeuvre(name).name == name
    d = make_manoeuvre("descent", x_lim=45.0, w_wp=0.15, waypoints=[(10, -2), (30, 5)])
    assert isinstance(d, Descent) and d.x_lim == 45.0
    assert d.waypoints == ((10.0, -2.0), (30.0, 5.0))


def test_manoeuvre_params():
    assert MANOEUVRE_PARAMS == {
        "descent": ("x_lim", "u_lim", "w_climb", "w_theta", "w_wp", "waypoints", "v0"),
        "hover": ("hover_steps",),
        "turnaround": ("w_climb",),
        "climb": ("x_lim", "w_theta"),
    }


def test_make_manoeuvre_unknown_name():
    with pytest.raises(ValueError, match=r"'loop'.*descent, hover, turnaround, climb"):
        make_manoeuvre("loop")


def test_make_manoeuvre_unknown_parameter():
    with pytest.raises(ValueError, match=r"'hover'.*x_lim.*hover_steps"):
        make_manoeuvre("hover", x_lim=30.0)
    with pytest.raises(ValueError, match="u_lim"):
        make_manoeuvre("climb", u_lim=25.0)


# ---------------------------------------------------------------- success (docs/MANOEUVRES.md)


@pytest.mark.parametrize(("z", "speed", "ok"), [
    (10.0, 22.5, True),     # exactly 10 m down, exactly 1.5x the start speed
    (9.99, 15.0, False),    # not deep enough
    (12.0, 22.51, False),   # too fast at the end (k > 2.25)
])
def test_descent_success_needs_depth_and_bounded_speed(z, speed, ok):
    out = Descent().step(st(x=31.0, z=z, speed=speed))
    assert out.terminated and out.reason == "x_lim" and out.success is ok


def test_descent_failure_never_succeeds():
    out = Descent().step(st(x=31.0, z=20.0, u=30.0, speed=30.0))
    assert out.terminated and out.reason == "u_above_u_lim" and not out.success
    assert not Descent().step(st(x=12.0, z=12.0)).success  # still flying


def test_hover_success_in_hover_or_near_it_at_the_time_limit():
    assert Hover().step(st(theta=math.pi / 2, u=0.0, w=0.0, q=0.0)).success
    near = st(theta=math.radians(109.0), u=1.2, w=-1.5, q=0.9, n=250)  # |v| 1.92 m/s
    out = Hover().step(near)
    assert out.reason == "hover_time" and out.success
    for bad in (dict(theta=math.radians(111.0)), dict(u=1.5, w=1.5), dict(q=-1.01)):
        out = Hover().step(st(**{"theta": 1.5, "u": 0.5, "w": 0.5, "q": 0.0, "n": 250, **bad}))
        assert out.terminated and not out.success, bad


def test_turnaround_and_climb_success():
    assert Turnaround().step(st(x=-0.1, n=400)).success
    assert Climb().step(st(x=31.0, z=-15.0)).success
    assert not Climb().step(st(x=31.0, z=-14.9)).success
    out = Climb().step(st(x=12.0, z=-20.0, u=6.0))
    assert out.reason == "u_below_7" and not out.success


def test_a_failed_success_test_says_which_part_failed():
    def missed(m, **kw):
        return m.step(st(**kw)).missed

    assert missed(Descent(), x=31.0, z=6.2) == "dropped 6.2 m < 10 m"
    assert missed(Descent(), x=31.0, z=12.0, speed=24.0) == "speed 1.60x start > 1.5x"
    assert missed(Descent(), x=31.0, z=4.0, speed=24.0) == \
        "dropped 4.0 m < 10 m; speed 1.60x start > 1.5x"
    assert missed(Descent(), x=31.0, z=-3.5) == "climbed 3.5 m, no 10 m drop"
    assert missed(Descent(), x=31.0, z=10.0, speed=22.5) is None  # succeeded
    assert missed(Descent(), x=31.0, z=20.0, u=30.0, speed=30.0) is None  # a limit broke
    assert missed(Descent(), x=12.0, z=12.0) is None  # still flying
    hover = dict(theta=1.5, u=0.5, w=0.5, q=0.0, n=250)
    assert missed(Hover(), **{**hover, "theta": math.radians(65.0)}) == \
        "pitch 65 deg outside 70..110"
    assert missed(Hover(), **{**hover, "u": 2.4, "w": -1.8, "q": 1.5}) == \
        "speed 3.0 > 2 m/s; pitch rate 1.50 > 1 rad/s"
    assert missed(Hover(), **hover) is None
    assert missed(Hover(), **{**hover, "n": 249, "theta": 0.0}) is None  # still flying
    assert missed(Climb(), x=31.0, z=-12.3) == "climbed 12.3 m < 15 m"
    assert missed(Climb(), x=12.0, z=-20.0, u=6.0) is None  # the speed limit broke
    assert missed(Turnaround(), x=-0.1, n=400) is None
