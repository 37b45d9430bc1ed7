"""Generate the JSBSim aircraft (and its standalone scenarios) from a fits file.

The reference model is tabulated over the full angle-of-attack range with breakpoints placed by
bisection where the curves bend, so that linear interpolation stays within `TABLE_TOLERANCE` of
each curve's full range. Everything that is smooth and cheap (the elevator cubic, the tail's
pitch-rate geometry) is written as JSBSim functions instead, so it is exact.

Output is byte-stable: numbers are printed with a fixed number of significant digits, no
timestamps or absolute paths are written, and breakpoints lie on a binary grid of degrees.
"""

from __future__ import annotations

import hashlib
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from lxml import etree

from . import __version__, physics
from .fits import Fits
from .model import CUBIC_POWERS, ReferenceModel

FT = 0.3048
N_TO_LBF = 1.0 / 4.4482216152605
#: Interpolation error allowed, as a fraction of each curve's full range (the issue asks 0.5%).
TABLE_TOLERANCE = 2e-6
#: Tail angles reach slightly beyond +-180 deg (downwash and setting), so their table is wider.
TAIL_RANGE_DEG = 200.0
THROTTLE_STEP = 0.025
AIRSPEED_MAX_MPS = 60.0

# Surface positions the aerodynamics read (outputs of the flight control system) ...
ELEVATOR = "fcs/mxs/elevator-rad"
THROTTLE = "fcs/mxs/throttle-norm"
# ... and the commands that drive them. The elevator command is in the model's own sign
# (positive = trailing edge up = nose up); JSBSim's standard normalised commands are summed in
# with JSBSim's sign (positive = nose down), so JSBSim's trim and autopilot systems work too.
ELEVATOR_CMD = "fcs/mxs/elevator-cmd-rad"
THROTTLE_CMD = "fcs/throttle-cmd-norm"
ACTUATOR_SWITCH = "fcs/mxs/actuator-on"
ALPHA = "aero/alpha-rad"
#: Aerodynamic pitch rate: body rate less the rotational turbulence, so turbulence reaches the tail.
PITCH_RATE_AERO = "velocities/q-aero-rad_sec"
#: The optional elevator servo (off unless ACTUATOR_SWITCH is 1): a first-order lag and a rate
#: limit typical of a hobby micro servo (0.1 s per 60 deg); not measured on the MXS2.
SERVO_TIME_CONSTANT_S = 0.04
SERVO_RATE_LIMIT_DPS = 600.0


def _num(v: float) -> str:
    """Ten significant digits: exact enough, and identical on every platform."""
    text = f"{float(v):.10g}"
    return "0" if text == "-0" else text


def breakpoints(f: Callable[[np.ndarray], np.ndarray], lo_deg: float, hi_deg: float,
                tol_fraction: float = TABLE_TOLERANCE, start_step_deg: float = 4.0,
                min_step_deg: float = 1.0 / 256) -> np.ndarray:
    """Breakpoints (deg) for a linear table of f(radians) within tol of f's full range."""
    dense = np.radians(np.linspace(lo_deg, hi_deg, 200_001))
    values = f(dense)
    tol = tol_fraction * float(np.ptp(values))
    probe = np.linspace(0.0, 1.0, 65)[1:-1]

    def error(a: float, b: float) -> float:
        x = a + (b - a) * probe
        ends = f(np.radians([a, b]))
        line = ends[0] + (ends[1] - ends[0]) * probe
        return float(np.max(np.abs(f(np.radians(x)) - line)))

    points = [lo_deg]
    edges = [*np.arange(lo_deg, hi_deg, start_step_deg)[1:], hi_deg]
    stack = [(lo_deg, edges[0]), *itertools.pairwise(edges)]
    stack.reverse()
    while stack:
        a, b = stack.pop()
        if b - a > min_step_deg and error(a, b) > tol:
            mid = 0.5 * (a + b)
            stack.extend([(mid, b), (a, mid)])
        else:
            points.append(b)
    return np.array(points)


# --- small lxml helpers ------------------------------------------------------------------------
def _el(parent: etree._Element, tag: str, text: str | None = None, **attrs: str) -> etree._Element:
    e = etree.SubElement(parent, tag, {k.rstrip("_"): v for k, v in attrs.items()})
    if text is not None:
        e.text = text
    return e


def _prop(parent: etree._Element, name: str) -> None:
    _el(parent, "property", name)


def _val(parent: etree._Element, v: float) -> None:
    _el(parent, "value", _num(v))


def _table_1d(parent: etree._Element, var: str, xs: np.ndarray, ys: np.ndarray) -> None:
    table = _el(parent, "table")
    _el(table, "independentVar", var, lookup="row")
    rows = "\n".join(f"{_num(x):>16} {_num(y):>18}" for x, y in zip(xs, ys, strict=True))
    _el(table, "tableData", "\n" + rows + "\n")


def _location(parent: etree._Element, name: str, x_m: float) -> None:
    loc = _el(parent, "location", name=name, unit="M")
    for axis, v in (("x", x_m), ("y", 0.0), ("z", 0.0)):
        _el(loc, axis, _num(v))


@dataclass(frozen=True)
class Tables:
    """The tabulated curves: breakpoints in radians and values."""

    alpha: np.ndarray
    cl_wing: np.ndarray
    alpha_cd: np.ndarray
    cd_wing: np.ndarray
    alpha_cm: np.ndarray
    cm_static: np.ndarray
    tail: np.ndarray
    tail_normal: np.ndarray


def build_tables(model: ReferenceModel, tol_fraction: float = TABLE_TOLERANCE) -> Tables:
    def table(f: Callable[[np.ndarray], np.ndarray], span: float) -> tuple[np.ndarray, np.ndarray]:
        deg = breakpoints(f, -span, span, tol_fraction)
        rad = np.radians(deg)
        return rad, f(rad)

    a_cl, cl = table(model.cl_wing, 180.0)
    a_cd, cd = table(model.cd_wing, 180.0)
    a_cm, cm = table(model.cm_static, 180.0)
    a_t, tn = table(model.tail_normal, TAIL_RANGE_DEG)
    return Tables(a_cl, cl, a_cd, cd, a_cm, cm, a_t, tn)


def _header(fits: Fits, what: str) -> str:
    return (
        f"\n  {what}\n"
        f"  Generated by jsbsim-mxs {__version__} (jsbsim-mxs generate) from {fits.path.name}\n"
        f"  sha256 {fits.sha256}\n"
        f"  elevator airspeed mode: {fits.elevator_airspeed_mode}\n"
        "  Do not edit: change the fits file and regenerate.\n"
    )


def aircraft_xml(fits: Fits, tables: Tables | None = None) -> bytes:
    model = ReferenceModel(fits)
    t = tables if tables is not None else build_tables(model)
    g, m, e = fits.geometry, fits.mass, fits.elevator
    root = etree.Element("fdm_config", name=fits.name, version="2.0", release="PRODUCTION")
    root.append(etree.Comment(_header(fits, f"{fits.description}: JSBSim aircraft.") + f"""
  Controls, through the <flight_control> section below:
    {ELEVATOR_CMD}  elevator command in rad, POSITIVE = TRAILING EDGE UP, which makes a
                 nose-UP pitching moment (opposite to the usual convention). The published
                 agents keep it within +-{e.limit_deg:g} deg; nothing here clips it.
    fcs/elevator-cmd-norm, fcs/pitch-trim-cmd-norm  JSBSim's standard commands, added in
                 with JSBSim's sign: +1 = {e.limit_deg:g} deg trailing edge DOWN (nose down).
    {THROTTLE_CMD}  throttle, 0..1 (the thrust fit goes negative at low throttle and airspeed).
    {ACTUATOR_SWITCH}  0 (default): ideal surfaces, as the published agents flew; 1: the
                 elevator goes through a servo with a {SERVO_TIME_CONSTANT_S:g} s lag and a
                 {SERVO_RATE_LIMIT_DPS:g} deg/s rate limit.
  Surface positions: {ELEVATOR} (rad, same sign) and {THROTTLE}.
  The aerodynamics read air-relative quantities only (true airspeed, alpha, and the
  aerodynamic pitch rate), so JSBSim's winds, gusts and turbulence act on them.
  Physics: only the longitudinal model exists (no lateral forces or moments, no ground
  reactions). Dynamic pressure uses the constant density of the fits file, not JSBSim's
  atmosphere. The planet below is a non-rotating sphere {physics.PLANET_RADIUS_M:g} m in
  radius with gravity {fits.environment.gravity_mps2:g} m/s2 where the aircraft flies.
  Fly it at dt = {physics.JSBSIM_DT:g} s with all four integrators set to 5
  (Adams-Bashforth 4), as jsbsim_mxs and the scripts in scripts/ do.
"""))

    fh = _el(root, "fileheader")
    _el(fh, "author", "jsbsim-mxs generator")
    _el(fh, "description", fits.description)
    _el(fh, "version", __version__)
    _el(fh, "note", f"fits {fits.path.name} sha256 {fits.sha256}")

    radius = physics.PLANET_RADIUS_M
    planet = _el(root, "planet", name="mxs-flat")
    _el(planet, "semimajor_axis", _num(radius), unit="M")
    _el(planet, "semiminor_axis", _num(radius), unit="M")
    _el(planet, "rotation_rate", "0", unit="RAD/SEC")
    # g0 at the start altitude: within +-50 m of it gravity varies by 3e-7 (measure_planet.py).
    gm = fits.environment.gravity_mps2 * (radius + physics.START_ALTITUDE_M) ** 2
    _el(planet, "GM", f"{gm:.12g}", unit="M3/SEC2")
    _el(planet, "J2", "0")

    metrics = _el(root, "metrics")
    _el(metrics, "wingarea", _num(g.wing_area_m2), unit="M2")
    _el(metrics, "wingspan", "1.1", unit="M")
    _el(metrics, "chord", _num(g.wing_chord_m), unit="M")
    _el(metrics, "htailarea", _num(g.tail_area_m2), unit="M2")
    _el(metrics, "htailarm", _num(-g.tail_arm_m), unit="M")
    # Structural x points aft: the reference point 0.03 m ahead of the CG is at x = -0.03 m.
    _location(metrics, "AERORP", -g.ref_point_forward_of_cg_m)
    _location(metrics, "VRP", 0.0)

    mb = _el(root, "mass_balance")
    _el(mb, "ixx", _num(m.ixx_kgm2), unit="KG*M2")
    _el(mb, "iyy", _num(m.iyy_kgm2), unit="KG*M2")
    _el(mb, "izz", _num(m.izz_kgm2), unit="KG*M2")
    _el(mb, "emptywt", _num(m.mass_kg), unit="KG")
    _location(mb, "CG", 0.0)

    _el(root, "ground_reactions")
    _flight_control(root, math.radians(e.limit_deg))

    ext = _el(root, "external_reactions")
    force = _el(ext, "force", name="thrust", frame="BODY")
    fn = _el(force, "function", name="propulsion/mxs/thrust-lbf")
    _el(fn, "description", "Thrust fit T(throttle, airspeed), tabulated in N, along body x "
                           "through the centre of mass")
    prod = _el(fn, "product")
    _val(prod, N_TO_LBF)
    taus = np.round(np.arange(0.0, 1.0 + THROTTLE_STEP / 2, THROTTLE_STEP), 6)
    speeds = np.arange(0.0, AIRSPEED_MAX_MPS + 0.5, 1.0)
    table = _el(prod, "table")
    _el(table, "independentVar", THROTTLE, lookup="row")
    _el(table, "independentVar", "aero/mxs/airspeed-mps", lookup="column")
    lines = ["      " + " ".join(f"{_num(v):>9}" for v in speeds)]
    for tau in taus:
        row = model.thrust(tau, speeds)
        lines.append(f"{_num(tau):>5} " + " ".join(f"{_num(v):>9}" for v in row))
    _el(table, "tableData", "\n" + "\n".join(lines) + "\n")
    loc = _el(force, "location", unit="M")
    for axis_name in "xyz":
        _el(loc, axis_name, "0")
    direction = _el(force, "direction")
    for axis, v in (("x", "1"), ("y", "0"), ("z", "0")):
        _el(direction, axis, v)

    aero = _el(root, "aerodynamics")
    rho_slug_ft3 = fits.environment.air_density_kgm3 * FT**3 / 14.59390294
    fn = _el(aero, "function", name="aero/mxs/airspeed-mps")
    prod = _el(fn, "product")
    _prop(prod, "velocities/vt-fps")
    _val(prod, FT)
    fn = _el(aero, "function", name="aero/mxs/qbar-psf")
    _el(fn, "description", "Dynamic pressure with the model's constant air density")
    prod = _el(fn, "product")
    _val(prod, 0.5 * rho_slug_ft3)
    _prop(prod, "velocities/vt-fps")
    _prop(prod, "velocities/vt-fps")

    def coefficient(name: str, desc: str, xs: np.ndarray, ys: np.ndarray) -> None:
        fn = _el(aero, "function", name=name)
        _el(fn, "description", desc)
        _table_1d(fn, ALPHA, xs, ys)

    coefficient("aero/mxs/cl-wing", "Wing lift coefficient CL_w(alpha), full range",
                t.alpha, t.cl_wing)
    coefficient("aero/mxs/cd-wing", "Wing drag coefficient CD_w(alpha), full range",
                t.alpha_cd, t.cd_wing)
    coefficient("aero/mxs/cm-static", "Static pitching moment coefficient Cm(alpha) from the "
                "tail, about the reference point", t.alpha_cm, t.cm_static)

    fn = _el(aero, "function", name="aero/mxs/alpha-tail-rad")
    _el(fn, "description", "Tail angle: alpha - downwash 2 CL_w/(pi AR) + tail setting")
    s = _el(fn, "sum")
    _prop(s, ALPHA)
    p = _el(s, "product")
    _val(p, -2.0 / (math.pi * g.downwash_aspect_ratio))
    _prop(p, "aero/mxs/cl-wing")
    _val(s, math.radians(g.tail_setting_deg))

    x_t_ft = g.tail_arm_m / FT
    fn = _el(aero, "function", name="aero/mxs/alpha-q-rad")
    _el(fn, "description", "Tail angle with the pitch-rate velocity -q x_t added (wraps at pi)")
    at2 = _el(fn, "atan2")
    num = _el(at2, "difference")
    p = _el(num, "product")
    _prop(p, "velocities/vt-fps")
    _prop(_el(p, "sin"), "aero/mxs/alpha-tail-rad")
    p = _el(num, "product")
    _prop(p, PITCH_RATE_AERO)
    _val(p, x_t_ft)
    p = _el(at2, "product")
    _prop(p, "velocities/vt-fps")
    _prop(_el(p, "cos"), "aero/mxs/alpha-tail-rad")

    for name, var in (("aero/mxs/tail-normal-q", "aero/mxs/alpha-q-rad"),
                      ("aero/mxs/tail-normal-static", "aero/mxs/alpha-tail-rad")):
        fn = _el(aero, "function", name=name)
        _el(fn, "description", f"CL_t cos a + CD_t sin a at a = {var}")
        _table_1d(fn, var, t.tail, t.tail_normal)

    fn = _el(aero, "function", name="aero/mxs/elevator-airspeed-mps")
    if fits.elevator_airspeed_mode == "published":
        _el(fn, "description", "V_e of the elevator term: pinned at 22 m/s in the published "
                               "model (its clamp had swapped bounds)")
        _val(fn, e.published_airspeed_mps)
    else:
        _el(fn, "description", "V_e of the elevator term: airspeed clamped into "
                               f"[{e.clamp_min_mps:g}, {e.clamp_max_mps:g}] m/s")
        mx = _el(fn, "max")
        _val(mx, e.clamp_min_mps)
        mn = _el(mx, "min")
        _val(mn, e.clamp_max_mps)
        _prop(mn, "aero/mxs/airspeed-mps")

    fn = _el(aero, "function", name="aero/mxs/dcm-elevator")
    _el(fn, "description", "Elevator increment: cubic in elevator (rad), throttle, V_e")
    total = _el(fn, "sum")
    factors = (ELEVATOR, THROTTLE, "aero/mxs/elevator-airspeed-mps")
    for c, powers in zip(e.cubic, CUBIC_POWERS, strict=True):
        if sum(powers) == 0:
            _val(total, c)
            continue
        p = _el(total, "product")
        _val(p, c)
        for name, n in zip(factors, powers, strict=True):
            for _ in range(n):
                _prop(p, name)

    def axis(name: str, *functions: tuple[str, str, Callable[[etree._Element], None]]) -> None:
        ax = _el(aero, "axis", name=name)
        for fname, desc, body in functions:
            fn = _el(ax, "function", name=fname)
            _el(fn, "description", desc)
            body(_el(fn, "product"))

    def qbar_s(p: etree._Element) -> None:
        _prop(p, "aero/mxs/qbar-psf")
        _prop(p, "metrics/Sw-sqft")

    axis("LIFT", ("aero/force/mxs/lift", "Wing lift",
                  lambda p: (qbar_s(p), _prop(p, "aero/mxs/cl-wing"))))
    axis("DRAG", ("aero/force/mxs/drag", "Wing drag",
                  lambda p: (qbar_s(p), _prop(p, "aero/mxs/cd-wing"))))

    def damping(p: etree._Element) -> None:
        _prop(p, "aero/mxs/qbar-psf")
        _val(p, x_t_ft * g.tail_area_m2 / FT**2)
        d = _el(p, "difference")
        _prop(d, "aero/mxs/tail-normal-q")
        _prop(d, "aero/mxs/tail-normal-static")

    axis("PITCH",
         ("aero/moment/mxs/static", "Static tail moment about the reference point",
          lambda p: (qbar_s(p), _prop(p, "metrics/cbarw-ft"), _prop(p, "aero/mxs/cm-static"))),
         ("aero/moment/mxs/elevator", "Elevator moment",
          lambda p: (qbar_s(p), _prop(p, "metrics/cbarw-ft"), _prop(p, "aero/mxs/dcm-elevator"))),
         ("aero/moment/mxs/pitch-rate", "Pitch-rate tail moment, free-stream qbar", damping))
    return _serialise(root)


def _flight_control(root: etree._Element, limit_rad: float) -> None:
    """Commands -> (optional servo) -> surface positions. With the servo off and JSBSim's norm
    commands at zero, every stage passes its input through unchanged, to the last bit."""
    fcs = _el(root, "flight_control", name="mxs2")
    for name in (ELEVATOR_CMD, THROTTLE_CMD, ACTUATOR_SWITCH):
        _el(fcs, "property", name, value="0")
    pitch = _el(fcs, "channel", name="Pitch")
    norm = _el(pitch, "summer", name="fcs/mxs/elevator-norm-sum")
    _el(norm, "input", "fcs/elevator-cmd-norm")
    _el(norm, "input", "fcs/pitch-trim-cmd-norm")
    gain = _el(pitch, "pure_gain", name="fcs/mxs/elevator-norm-rad")
    _el(gain, "input", "fcs/mxs/elevator-norm-sum")
    _el(gain, "gain", _num(-limit_rad))
    total = _el(pitch, "summer", name="fcs/mxs/elevator-demand-rad")
    _el(total, "input", ELEVATOR_CMD)
    _el(total, "input", "fcs/mxs/elevator-norm-rad")
    servo = _el(pitch, "actuator", name="fcs/mxs/elevator-servo-rad")
    _el(servo, "input", "fcs/mxs/elevator-demand-rad")
    _el(servo, "lag", _num(1.0 / SERVO_TIME_CONSTANT_S))
    _el(servo, "rate_limit", _num(math.radians(SERVO_RATE_LIMIT_DPS)))
    switch = _el(pitch, "switch", name="fcs/mxs/elevator-switch")
    _el(switch, "default", value="fcs/mxs/elevator-demand-rad")
    _el(switch, "test", f"{ACTUATOR_SWITCH} == 1", logic="AND", value="fcs/mxs/elevator-servo-rad")
    _el(switch, "output", ELEVATOR)
    throttle = _el(fcs, "channel", name="Throttle")
    thr = _el(throttle, "pure_gain", name="fcs/mxs/throttle-pass")
    _el(thr, "input", THROTTLE_CMD)
    _el(thr, "gain", "1")
    _el(thr, "output", THROTTLE)


def _serialise(root: etree._Element) -> bytes:
    etree.indent(root, space="  ")
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def init_xml(fits: Fits, name: str, airspeed: float = 15.0,
             altitude_m: float = physics.START_ALTITUDE_M) -> bytes:
    """An initialisation file at the published trim point (level flight at the origin)."""
    trim = fits.published_trim(airspeed)
    a = math.radians(trim.alpha_deg)
    root = etree.Element("initialize", name=name)
    root.append(etree.Comment(_header(fits, f"Published {airspeed:g} m/s start: level flight, "
                                            f"alpha = theta = {trim.alpha_deg:.6g} deg.")))
    for tag, v, unit in (("ubody", airspeed * math.cos(a), "M/SEC"), ("vbody", 0.0, "M/SEC"),
                         ("wbody", airspeed * math.sin(a), "M/SEC"), ("latitude", 0.0, "DEG"),
                         ("longitude", 0.0, "DEG"), ("phi", 0.0, "DEG"),
                         ("theta", trim.alpha_deg, "DEG"), ("psi", 0.0, "DEG"),
                         ("altitude", altitude_m, "M")):
        _el(root, tag, _num(v), unit=unit)
    return _serialise(root)


SCENARIOS = {
    "mxs2_level": ("Level flight from the published 15 m/s start, trim controls held", 10.0, []),
    "mxs2_doublet": ("Elevator doublet: +5 deg then -5 deg about trim for 0.5 s each",
                     6.0, [(1.0, 5.0, None), (1.5, -5.0, None), (2.0, 0.0, None)]),
    "mxs2_pullup": ("Full throttle and full up elevator (+30 deg) towards the vertical",
                    3.0, [(0.5, None, 30.0)]),
}


def script_xml(fits: Fits, name: str) -> bytes:
    """A runscript flown by the stock `jsbsim` command from the repository root."""
    desc, end, events = SCENARIOS[name]
    trim = fits.published_trim(15.0)
    root = etree.Element("runscript", name=name)
    root.append(etree.Comment(_header(fits, desc)))
    rate = 1 / physics.JSBSIM_DT
    _el(root, "description", f"{desc}. Run from the repository root with: jsbsim --root=. "
        f"--script=scripts/{name}.xml --simulation-rate={rate:g} (writes {name}.csv). "
        "Elevator is positive trailing edge up (nose up).")
    _el(root, "use", aircraft=fits.name, initialize="published_15ms")
    run = _el(root, "run", start="0", end=_num(end), dt=_num(physics.JSBSIM_DT))
    for prop, v in physics.INTEGRATORS.items():
        _el(run, "property", prop, value=str(v))
    eta0 = math.radians(trim.elevator_deg)
    _el(run, "property", ELEVATOR_CMD, value=_num(eta0))
    _el(run, "property", THROTTLE_CMD, value=_num(trim.throttle))
    for i, (time, d_eta_deg, eta_deg) in enumerate(events):
        ev = _el(run, "event", name=f"step {i + 1}")
        _el(ev, "condition", f"simulation/sim-time-sec ge {_num(time)}")
        if eta_deg is not None:  # absolute elevator with full throttle
            _el(ev, "set", name=ELEVATOR_CMD, value=_num(math.radians(eta_deg)))
            _el(ev, "set", name=THROTTLE_CMD, value="1")
        else:
            _el(ev, "set", name=ELEVATOR_CMD, value=_num(eta0 + math.radians(d_eta_deg)))
    out = _el(root, "output", name=f"{name}.csv", type="CSV", rate="100")
    for prop in ("position/from-start-neu-n-ft", "position/h-sl-ft", "velocities/u-fps",
                 "velocities/w-fps", "velocities/q-rad_sec", "attitude/theta-rad",
                 "aero/alpha-rad", "velocities/vt-fps", ELEVATOR, THROTTLE):
        _el(out, "property", prop)
    return _serialise(root)


#: The gust-and-turbulence scenario: light Dryden turbulence at 30 m and a 2 m/s 1-cosine
#: updraft gust from 2 s (0.5 s rise, 0.5 s hold, 0.5 s fall), trim controls held.
WIND_SCENARIO = "mxs2_gust_turbulence"
WIND_HEIGHT_M = 30.0


def wind_script_xml(fits: Fits) -> bytes:
    """A runscript in moving air, flown by the stock `jsbsim` command from the repository root."""
    from .wind import FT as WFT
    from .wind import SEVERITIES

    name = WIND_SCENARIO
    desc = (f"Level flight from the published 15 m/s start at {WIND_HEIGHT_M:g} m, trim controls "
            "held, in light MIL-spec (Dryden) turbulence, with a 2 m/s updraft 1-cosine gust "
            "from 2 s (0.5 s rise, hold and fall)")
    trim = fits.published_trim(15.0)
    root = etree.Element("runscript", name=name)
    root.append(etree.Comment(_header(fits, desc)))
    rate = 1 / physics.JSBSIM_DT
    _el(root, "description", f"{desc}. Run from the repository root with: jsbsim --root=. "
        f"--script=scripts/{name}.xml --simulation-rate={rate:g} (writes {name}.csv).")
    _el(root, "use", aircraft=fits.name, initialize="published_15ms_30m")
    run = _el(root, "run", start="0", end="8", dt=_num(physics.JSBSIM_DT))
    for prop, v in physics.INTEGRATORS.items():
        _el(run, "property", prop, value=str(v))
    _el(run, "property", ELEVATOR_CMD, value=_num(math.radians(trim.elevator_deg)))
    _el(run, "property", THROTTLE_CMD, value=_num(trim.throttle))
    w20, index = SEVERITIES["light"]
    for prop, v in (("atmosphere/randomseed", "1"), ("atmosphere/turb-type", "3"),
                    ("atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps", _num(w20 / WFT)),
                    ("atmosphere/turbulence/milspec/severity", str(index))):
        _el(run, "property", prop, value=v)
    ev = _el(run, "event", name="updraft gust")
    _el(ev, "condition", "simulation/sim-time-sec ge 2")
    for prop, v in (("startup-duration-sec", "0.5"), ("steady-duration-sec", "0.5"),
                    ("end-duration-sec", "0.5"), ("frame", "3"),
                    ("magnitude-ft_sec", _num(2.0 / WFT)), ("X-velocity-ft_sec", "0"),
                    ("Y-velocity-ft_sec", "0"), ("Z-velocity-ft_sec", "-1"), ("start", "1")):
        _el(ev, "set", name=f"atmosphere/cosine-gust/{prop}", value=v)
    out = _el(root, "output", name=f"{name}.csv", type="CSV", rate="100")
    for prop in ("position/from-start-neu-n-ft", "position/h-sl-ft", "velocities/u-fps",
                 "velocities/w-fps", "velocities/q-rad_sec", "attitude/theta-rad",
                 "aero/alpha-rad", "velocities/vt-fps", "atmosphere/total-wind-north-fps",
                 "atmosphere/total-wind-down-fps"):
        _el(out, "property", prop)
    return _serialise(root)


def generated_files(fits: Fits, root: Path) -> dict[Path, bytes]:
    """Every file the generator owns, path -> content."""
    craft = root / "aircraft" / fits.name
    files = {
        craft / f"{fits.name}.xml": aircraft_xml(fits),
        craft / "published_15ms.xml": init_xml(fits, "published_15ms"),
        craft / "published_15ms_30m.xml": init_xml(fits, "published_15ms_30m",
                                                   altitude_m=WIND_HEIGHT_M),
    }
    for name in SCENARIOS:
        files[root / "scripts" / f"{name}.xml"] = script_xml(fits, name)
    files[root / "scripts" / f"{WIND_SCENARIO}.xml"] = wind_script_xml(fits)
    return files


def digest(content: bytes) -> str:
    return hashlib.sha256(content).hexdigest()[:12]
