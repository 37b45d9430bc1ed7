"""The classical autopilot: its schedule is the design on the current aircraft, JSBSim flies it
as the linear model predicts, its margins hold, the generated JSBSim system flies as the Python
does and is inert when disengaged, and the stock scenario holds speed and altitude."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from jsbsim_mxs.aero import autopilot_xml
from jsbsim_mxs.control import autopilot, design, report
from jsbsim_mxs.control.autopilot import Autopilot, Schedule, load_schedule
from jsbsim_mxs.flight.scenario import run_scenario
from jsbsim_mxs.flight.sim import Simulator
from jsbsim_mxs.flight.trim import find_trim


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator()


@pytest.fixture(scope="module")
def points(sim):
    return design.design(sim)


def test_committed_schedule_is_the_design_on_this_aircraft(points):
    # `jsbsim-mxs autopilot --write` rewrites it; a changed aircraft must be redesigned.
    committed, fresh = load_schedule(), Schedule.from_points(points)
    assert committed.airspeeds == fresh.airspeeds == design.AIRSPEEDS
    for a, b in zip(committed.gains, fresh.gains, strict=True):
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(committed.elevator, fresh.elevator, rtol=1e-9)


def test_every_design_point_is_stable_with_margins(points):
    for p in points:
        phi, gam = design.closed_loop_model(p.model)
        # The slowest poles are the integrators (time constant ~6 s at 0.01 s: |z| 0.9984).
        assert np.max(np.abs(np.linalg.eigvals(phi - gam @ p.gain))) < 0.999
        for ch in (0, 1):
            m = design.margins(p, ch, 1500)
            assert m["phase_margin_deg"] >= 55.0, (p.airspeed, ch, m)
            assert m["gain_margin_up_db"] >= 10.0, (p.airspeed, ch, m)
            assert m["delay_margin_s"] >= 0.03, (p.airspeed, ch, m)


def test_jsbsim_flies_the_steps_as_the_linear_model_predicts(sim):
    # Measured 0.067 m/s and 0.018 m at 15 m/s: the tolerances leave room for nothing more.
    s = report.steps(sim, load_schedule(), 15.0, seconds=12.0)
    assert s["airspeed"]["max_gap_airspeed_mps"] < 0.10
    assert s["airspeed"]["max_gap_altitude_m"] < 0.06
    assert s["altitude"]["max_gap_altitude_m"] < 0.04
    assert s["airspeed"]["jsbsim"]["overshoot_pct"] < 12.0
    assert s["altitude"]["jsbsim"]["rise_s"] < 1.0


def test_it_holds_in_light_and_moderate_turbulence(sim):
    planar = Simulator(planar=True)
    light = report.tracking(planar, load_schedule(), "turbulence light", 2, seconds=15.0)
    moderate = report.tracking(planar, load_schedule(), "turbulence moderate", 2, seconds=15.0)
    assert light["airspeed_max_mps"] < 1.5 and light["altitude_max_m"] < 1.5, light
    assert moderate["airspeed_max_mps"] < 4.0 and moderate["altitude_max_m"] < 4.0, moderate
    assert light["heading_change_max_deg"] < 2.0 and moderate["heading_change_max_deg"] < 2.0


def test_planar_turbulence_keeps_the_longitudinal_aircraft_on_its_heading(sim):
    # Without it the aircraft yaws away (measured: sideslip past 70 deg by 9 s in light
    # turbulence); with it, the longitudinal aircraft's default, the same flight stays within
    # a degree. The 6-DoF aircraft has its own lateral aerodynamics and is not held.
    wild = report.tracking(Simulator(planar=False), load_schedule(), "turbulence light", 1,
                           seconds=10.0)
    assert wild["heading_change_max_deg"] > 20.0
    assert sim.planar and not Simulator(six_dof=True).planar
    planar = report.tracking(sim, load_schedule(), "turbulence light", 1, seconds=10.0)
    assert planar["heading_change_max_deg"] < 1.0


def test_it_recovers_from_a_hover_to_level_flight(sim):
    from jsbsim_mxs.flight.sim import Start

    rows = report.hold(sim, Autopilot(), Start(0.3, 0.0, math.radians(88.0), throttle=0.45),
                       15.0, 0.0, 8.0)
    assert abs(rows[-1, 1] - 15.0) < 0.5 and abs(rows[-1, 2]) < 0.5
    assert -8.0 < rows[:, 2].min() < -1.0  # it loses height on the way: measured 5.9 m


def test_the_system_file_matches_the_python_constants():
    assert autopilot_xml.CLIP == autopilot.CLIP
    assert autopilot_xml.ELEVATOR_RATE_LIMIT == design.ELEVATOR_RATE_LIMIT
    assert autopilot_xml.ELEVATOR_LIMIT == design.ELEVATOR_LIMIT
    assert autopilot_xml.THROTTLE_RATE_LIMIT == design.THROTTLE_RATE_LIMIT


def test_the_jsbsim_system_flies_as_the_python_autopilot(sim):
    trim = find_trim(sim, 15.0)
    sim.reload()
    s = sim.reset(trim.start())
    f = sim.fdm
    for prop, v in (("ap/elevator-rad", trim.elevator), ("ap/throttle", trim.throttle),
                    ("ap/airspeed-ref-mps", 16.0),
                    ("ap/altitude-ref-m", f["position/h-sl-meters"]), ("ap/engaged", 1.0)):
        f[prop] = v
    jsb = []
    for _ in range(800):
        s = sim.step()
        jsb.append((sim.airspeed, -s[2]))
    f["ap/engaged"] = 0.0
    py = report.hold(sim, Autopilot(), trim.start(), 16.0, 0.0, 8.0)
    gap = np.abs(np.array(jsb) - py[:, 1:3])
    assert gap[:, 0].max() < 0.03 and gap[:, 1].max() < 0.005  # measured 0.018 m/s, 1.1 mm


def test_the_disengaged_system_changes_no_bit(tmp_path):
    # The same flight with and without the <system> line in the aircraft file.
    import shutil

    from jsbsim_mxs.envs.env import MXSEnv
    from jsbsim_mxs.paths import jsbsim_root

    shutil.copytree(jsbsim_root() / "aircraft", tmp_path / "aircraft")
    craft = tmp_path / "aircraft" / "mxs2" / "mxs2.xml"
    text = craft.read_text()
    line = f'  <system file="{autopilot_xml.SYSTEM_NAME}"/>\n'
    assert line in text
    craft.write_text(text.replace(line, ""))

    def flight(root):
        env = MXSEnv("descent", root=root, wind={"turbulence": {"severity": "light"}})
        out = [env.reset(seed=3)[0]]
        for k in range(150):
            out.append(env.step([0.3 * math.sin(k / 20), 0.5])[0])
        return np.array(out)

    assert np.array_equal(flight(None), flight(str(tmp_path)))


def test_the_stock_scenario_holds_speed_and_altitude(tmp_path):
    path = run_scenario(autopilot_xml.SCENARIO, tmp_path)
    with path.open() as fh:
        rows = np.array([[float(x) for x in r] for r in list(csv.reader(fh))[1:]])
    t, v, h = rows[:, 0], rows[:, 1] * 0.3048, rows[:, 2]
    h0 = 1000.0

    def worst(lo, hi, y, target):
        m = (t >= lo) & (t <= hi)
        return float(np.max(np.abs(y[m] - target)))

    # Measured: 8e-5 m/s, 0.026 m/s, 0.10 m, 0.17 m.
    assert worst(5, 10, v, 15.0) < 0.01
    assert worst(20, 25, v, 18.0) < 0.05
    assert worst(35, 40, h, h0 + 5.0) < 0.2
    assert worst(0, 25, h, h0) < 0.3
