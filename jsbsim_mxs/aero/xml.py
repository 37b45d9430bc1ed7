"""Generate the JSBSim aircraft (and its standalone scenarios) from a fits file.

The reference model is tabulated over the full angle-of-attack range with breakpoints placed by
bisection where the curves bend, so that linear interpolation stays within `TABLE_TOLERANCE` of
each curve's full range. Everything that is smooth and cheap (the elevator cubic, the tail's
pitch-rate geometry) is written as JSBSim functions instead, so it is exact.

Output is byte-stable: numbers are printed with a fixed number of significant digits, no
timestamps or absolute paths are written, and breakpoints lie on a binary grid of degrees.

Length: one room, the generator, as a run of short writers that share the element helpers and
the property names: the aircraft file section by section (`aircraft_xml`), its lateral
aerodynamics, its flight control, then the initialisation files and the stock scripts
(`generated_files` lists every file). The scripts could move to a module of their own once the
helpers and names do.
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

from ..paths import LONGITUDINAL_BUILD
from ..version import __version__
from . import autopilot_xml, physics
from .airframe import POINT_MASS_NAMES, SCALE_PROPERTIES
from .fits import Fits, Section
from .lateral import LateralModel
from .model import CUBIC_POWERS, ReferenceModel

FT = 0.3048
N_TO_LBF = 1.0 / 4.4482216152605
#: Interpolation error allowed, as a fraction of each curve's full range (the issue asks 0.5%).
TABLE_TOLERANCE = 2e-6
#: The wing strips' section curves (16 copies each): 1e-4 of their range.
STRIP_TABLE_TOLERANCE = 1e-4
#: Tail angles reach slightly beyond +-180 deg (downwash and setting), so their table is wider.
TAIL_RANGE_DEG = 200.0
THROTTLE_STEP = 0.025
AIRSPEED_MAX_MPS = 60.0

# Surface positions the aerodynamics read (outputs of the flight control system) ...
ELEVATOR = "fcs/mxs/elevator-rad"
THROTTLE = "fcs/mxs/throttle-norm"
AILERON = "fcs/mxs/aileron-rad"
RUDDER = "fcs/mxs/rudder-rad"
# ... and the commands that drive them. The elevator command is in the model's own sign
# (positive = trailing edge up = nose up); JSBSim's standard normalised commands are summed in
# with JSBSim's sign (positive = nose down), so JSBSim's trim and autopilot systems work too.
ELEVATOR_CMD = "fcs/mxs/elevator-cmd-rad"
THROTTLE_CMD = "fcs/throttle-cmd-norm"
ACTUATOR_SWITCH = "fcs/mxs/actuator-on"
#: JSBSim's trim moves the throttle of each engine (FGTrimAxis sets fcs/throttle-cmd-norm[i] for
#: i below the number of engines): with none, do_trim fails "udot doesn't appear to be
#: trimmable". So the aircraft has one electric engine of 0 W on a direct thruster: it makes no
#: force, moment or mass, and gives the trim the throttle the thrust fit (an external force,
#: unchanged, so every flight is bit-identical) already reads.
ENGINE, THRUSTER = "mxs2_trim_throttle", "mxs2_direct"
ALPHA = "aero/alpha-rad"
#: Aerodynamic pitch rate: body rate less the rotational turbulence, so turbulence reaches the tail.
PITCH_RATE_AERO = "velocities/q-aero-rad_sec"
#: The optional elevator servo (off unless ACTUATOR_SWITCH is 1): a first-order lag and a rate
#: limit typical of a hobby micro servo (0.1 s per 60 deg); not measured on the MXS2.
SERVO_TIME_CONSTANT_S = 0.04
SERVO_RATE_LIMIT_DPS = 600.0
AILERON_CMD = "fcs/mxs/aileron-cmd-rad"
RUDDER_CMD = "fcs/mxs/rudder-cmd-rad"
#: 1 (default): the lateral aerodynamics act. The longitudinal environment sets 0, so that its
#: aircraft stays the longitudinal-only one whatever the air does (turbulence has side gusts).
LATERAL_ON = "fcs/mxs/lateral-on"
BETA = "aero/beta-rad"
#: The fin-angle and aileron tables span +-120 deg (the fin angle plus a full rudder stays well
#: inside); their 4-degree start grid from -120 puts a breakpoint at exactly 0, so a centred
#: control and zero sideslip look up exactly 0.
LATERAL_TABLE_DEG = 120.0
SLUG = 14.59390294


def _num(v: float) -> str:
    """Ten significant digits: exact enough, and identical on every platform."""
    text = f"{float(v):.10g}"
    return "0" if text == "-0" else text


def breakpoints(f: Callable[[np.ndarray], np.ndarray], lo_deg: float, hi_deg: float,
                tol_fraction: float = TABLE_TOLERANCE, start_step_deg: float = 4.0,
                min_step_deg: float = 1.0 / 256) -> np.ndarray:
    """Breakpoints (deg) for a linear table of f(radians) within tol of f's full range: each
    interval, from `start_step_deg` wide, is halved while a line between its ends misses f by
    more than tol at any of 63 probes inside it (down to `min_step_deg`). The intervals of one
    halving are judged in one call of f (f works elementwise, so each value is as one interval
    at a time would compute it); the points are the accepted intervals' ends, in order."""
    dense = np.radians(np.linspace(lo_deg, hi_deg, 200_001))
    values = f(dense)
    tol = tol_fraction * float(np.ptp(values))
    probe = np.linspace(0.0, 1.0, 65)[1:-1]

    def errors(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        x = a[:, None] + (b - a)[:, None] * probe
        ends = f(np.radians(np.stack([a, b])))
        line = ends[0][:, None] + (ends[1] - ends[0])[:, None] * probe
        inside = f(np.radians(x.ravel())).reshape(x.shape)
        return np.max(np.abs(inside - line), axis=1)

    edges = [*np.arange(lo_deg, hi_deg, start_step_deg)[1:], hi_deg]
    pending = [(lo_deg, edges[0]), *itertools.pairwise(edges)]
    accepted: list[tuple[float, float]] = []
    while pending:
        wide = [(a, b) for a, b in pending if b - a > min_step_deg]
        accepted += [(a, b) for a, b in pending if not b - a > min_step_deg]
        pending = []
        if wide:
            a, b = (np.array(v) for v in zip(*wide, strict=True))
            for (lo, hi), err in zip(wide, errors(a, b), strict=True):
                if err > tol:
                    mid = 0.5 * (lo + hi)
                    pending += [(lo, mid), (mid, hi)]
                else:
                    accepted.append((lo, hi))
    return np.array([lo_deg, *(b for _, b in sorted(accepted))])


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


def _location(parent: etree._Element, name: str | None, x_m: float) -> None:
    loc = (_el(parent, "location", unit="M") if name is None
           else _el(parent, "location", name=name, unit="M"))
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


@dataclass(frozen=True)
class LateralTables:
    """The tabulated lateral curves: breakpoints in radians and values."""

    alpha_stalled: np.ndarray
    stalled: np.ndarray          # 1 - the wing's attached-flow window
    alpha_aileron: np.ndarray
    aileron_alpha: np.ndarray    # aileron effectiveness against alpha
    aileron: np.ndarray
    saturation: np.ndarray       # aileron saturation G
    fin_angle: np.ndarray
    fin_forward: np.ndarray      # fin normal-force curve, forward flow
    alpha_normal: np.ndarray     # the wing strips' section curves (jsbsim_mxs.aero.strips)
    normal: np.ndarray
    alpha_axial: np.ndarray
    axial: np.ndarray
    alpha_kappa: np.ndarray
    kappa: np.ndarray


def build_lateral_tables(lat: LateralModel,
                         tol_fraction: float = TABLE_TOLERANCE) -> LateralTables:
    def table(f: Callable[[np.ndarray], np.ndarray], span: float,
              tol: float = tol_fraction) -> tuple[np.ndarray, ...]:
        deg = breakpoints(f, -span, span, tol)
        assert 0.0 in deg  # exact zeros at zero input
        rad = np.radians(deg)
        return rad, f(rad)

    a_s, stalled = table(lambda a: 1.0 - lat.wing_attached(a), 180.0)
    a_a, ail_alpha = table(lat.aileron_alpha, 180.0)
    da, sat = table(lat.aileron_saturation, LATERAL_TABLE_DEG)
    sig, fin = table(lat.fin_forward, LATERAL_TABLE_DEG)
    ws = lat.strips  # one table per strip: looser, or they would hold 70k rows
    strips = (*table(ws.normal, 180.0, STRIP_TABLE_TOLERANCE),
              *table(ws.axial, 180.0, STRIP_TABLE_TOLERANCE),
              *table(ws.kappa, 180.0, STRIP_TABLE_TOLERANCE))
    return LateralTables(a_s, stalled, a_a, ail_alpha, da, sat, sig, fin, *strips)


def _header(fits: Fits, what: str) -> str:
    return (
        f"\n  {what}\n"
        f"  Generated by jsbsim-mxs {__version__} (jsbsim-mxs generate) from {fits.path.name}\n"
        f"  sha256 {fits.sha256}\n"
        f"  elevator airspeed mode: {fits.elevator_airspeed_mode}\n"
        "  Do not edit: change the fits file and regenerate.\n"
    )


#: Why the longitudinal build exists (its header says it).
_BUILD_NOTE = ("The same aircraft without the lateral functions and controls: the longitudinal\n"
               "  environment (MXS-v0) loads it, as it flies the 6-DoF file with\n"
               f"  {LATERAL_ON} = 0 bit for bit, in less time per frame (JSBSim evaluates\n"
               "  every function every frame, the gated lateral ones too).")

_LONGITUDINAL_ONLY = ("only the longitudinal model exists (no lateral forces or moments, "
                      "no ground\n  reactions).")


def _with_lateral(fits: Fits, header: str) -> str:
    """The header comment of a 6-DoF aircraft: the lateral controls and physics added."""
    if not fits.has_lateral:
        return header
    lat = fits.sections["lateral"]
    a_lim, r_lim = lat.aileron_limit_deg, lat.rudder_limit_deg
    header = header.replace(_LONGITUDINAL_ONLY, (
        "the published longitudinal model and the lateral-directional\n"
        "  model of the fits file's [lateral] table (jsbsim_mxs.lateral, docs/LATERAL.md). The\n"
        "  lateral side force is a body-axis force at the reference point (external force\n"
        "  'side'); Ixz = 0 (not known). No ground reactions.\n "))
    assert "[lateral]" in header
    header = header.replace("1: the\n                 elevator goes through a servo",
                            "1: the\n                 surfaces go through a servo")
    return header + f"""  Lateral controls, through channels like the elevator's:
    {AILERON_CMD}  aileron command in rad, (left - right trailing-edge angle) / 2:
                 POSITIVE rolls RIGHT WING DOWN (positive rolling moment); servo travel
                 +-{a_lim:g} deg (the environment holds it there; nothing here clips it).
    {RUDDER_CMD}   rudder command in rad: POSITIVE gives a positive (rightward) side force
                 and a negative (nose-left) yawing moment; servo travel +-{r_lim:g} deg.
    fcs/aileron-cmd-norm, fcs/roll-trim-cmd-norm, fcs/rudder-cmd-norm, fcs/yaw-trim-cmd-norm
                 JSBSim's standard commands, added in with the same signs: +1 = full travel.
  Lateral surface positions: {AILERON} and {RUDDER} (rad, same signs).
    {LATERAL_ON}  1 (default): the lateral aerodynamics act; 0: they are off (exactly
                 the longitudinal-only aircraft), as the longitudinal environment flies it.
"""


def aircraft_xml(fits: Fits, tables: Tables | None = None,
                 lateral_tables: LateralTables | None = None, build_of: str | None = None) -> bytes:
    """The aircraft file, its sections in JSBSim's order; the tables are built from the
    reference model unless given. `build_of`: the file is the longitudinal build of that
    6-DoF aircraft file (`fits` without its lateral table), and its header says so."""
    model = ReferenceModel(fits)
    t = tables if tables is not None else build_tables(model)
    root = etree.Element("fdm_config", name=fits.name, version="2.0", release="PRODUCTION")
    root.append(etree.Comment(_aircraft_comment(fits, build_of)))
    _fileheader(root, fits)
    _planet(root, fits)
    _metrics(root, fits.geometry)
    _mass_balance(root, fits.mass)
    _propulsion(root)
    lateral_limits = None
    if fits.has_lateral:
        lat_table = fits.sections["lateral"]
        lateral_limits = (math.radians(lat_table.aileron_limit_deg),
                          math.radians(lat_table.rudder_limit_deg))
    _flight_control(root, math.radians(fits.elevator.limit_deg), lateral_limits)
    ext = _el(root, "external_reactions")
    _thrust_force(ext, model)
    aero = _el(root, "aerodynamics")
    _air_data_functions(aero, fits)
    _coefficient_functions(aero, t)
    _tail_functions(aero, fits.geometry, t)
    _elevator_functions(aero, fits)
    if fits.has_lateral:
        lat = LateralModel(fits)
        lt = lateral_tables if lateral_tables is not None else build_lateral_tables(lat)
        _lateral_side_force(ext, fits)
        _lateral_functions(aero, fits, lat, lt)
    _longitudinal_axes(aero, fits.geometry)
    if fits.has_lateral:
        _lateral_axes(aero)
    return _serialise(root)


def _aircraft_comment(fits: Fits, build_of: str | None = None) -> str:
    """The comment heading the aircraft file: what it is, its controls and its physics."""
    e = fits.elevator
    what = f"{fits.description}: JSBSim aircraft."
    if build_of is not None:
        what = (f"{fits.description}: JSBSim aircraft, the longitudinal build of {build_of}.\n"
                f"  {_BUILD_NOTE}")
    return _with_lateral(fits, _header(fits, what) + f"""
  Controls, through the <flight_control> section below:
    {ELEVATOR_CMD}  elevator command in rad, POSITIVE = TRAILING EDGE UP, which makes a
                 nose-UP pitching moment (opposite to the usual convention). The published
                 agents keep it within +-{e.limit_deg:g} deg; nothing here clips it.
    fcs/elevator-cmd-norm, fcs/pitch-trim-cmd-norm  JSBSim's standard commands, added in
                 with JSBSim's sign: +1 = {e.limit_deg:g} deg trailing edge DOWN (nose down).
    {THROTTLE_CMD}  throttle, 0..1 (the thrust fit goes negative at low throttle and airspeed).
                 It is the throttle of the one engine, {ENGINE} (0 W, no thrust): it gives
                 JSBSim's trim (do_trim, do_simple_trim) a throttle; the thrust is the fit,
                 the external force below.
    {ACTUATOR_SWITCH}  0 (default): ideal surfaces, as the published agents flew; 1: the
                 elevator goes through a servo with a {SERVO_TIME_CONSTANT_S:g} s lag and a
                 {SERVO_RATE_LIMIT_DPS:g} deg/s rate limit.
  Uncertain airframe (jsbsim_mxs.aero.airframe; the defaults are the model itself):
    aero/mxs/scale/lift, drag, pitching-moment, elevator, pitch-damping and
    propulsion/mxs/scale/thrust multiply those terms (default 1); the point masses
    uncertainty-centre, -aft, -fore (weightless by default) move the mass, CG and inertia.
  Surface positions: {ELEVATOR} (rad, same sign) and {THROTTLE}.
  The aerodynamics read air-relative quantities only (true airspeed, alpha, and the
  aerodynamic pitch rate), so JSBSim's winds, gusts and turbulence act on them.
  Physics: only the longitudinal model exists (no lateral forces or moments, no ground
  reactions). Dynamic pressure uses the constant density of the fits file, not JSBSim's
  atmosphere. The planet below is a non-rotating sphere {physics.PLANET_RADIUS_M:g} m in
  radius with gravity {fits.environment.gravity_mps2:g} m/s2 where the aircraft flies.
  Fly it at dt = {physics.JSBSIM_DT:g} s with all four integrators set to 5
  (Adams-Bashforth 4), as jsbsim_mxs and the scripts in scripts/ do.
""")


def _fileheader(root: etree._Element, fits: Fits) -> None:
    fh = _el(root, "fileheader")
    _el(fh, "author", "jsbsim-mxs generator")
    _el(fh, "description", fits.description)
    _el(fh, "version", __version__)
    _el(fh, "note", f"fits {fits.path.name} sha256 {fits.sha256}")


def _planet(root: etree._Element, fits: Fits) -> None:
    """A non-rotating sphere whose gravity at the start altitude is the fits file's."""
    radius = physics.PLANET_RADIUS_M
    planet = _el(root, "planet", name="mxs-flat")
    _el(planet, "semimajor_axis", _num(radius), unit="M")
    _el(planet, "semiminor_axis", _num(radius), unit="M")
    _el(planet, "rotation_rate", "0", unit="RAD/SEC")
    # g0 at the start altitude: within +-50 m of it gravity varies by 3e-7 (measure_planet.py).
    gm = fits.environment.gravity_mps2 * (radius + physics.START_ALTITUDE_M) ** 2
    _el(planet, "GM", f"{gm:.12g}", unit="M3/SEC2")
    _el(planet, "J2", "0")


def _metrics(root: etree._Element, g: Section) -> None:
    metrics = _el(root, "metrics")
    _el(metrics, "wingarea", _num(g.wing_area_m2), unit="M2")
    _el(metrics, "wingspan", "1.1", unit="M")
    _el(metrics, "chord", _num(g.wing_chord_m), unit="M")
    _el(metrics, "htailarea", _num(g.tail_area_m2), unit="M2")
    _el(metrics, "htailarm", _num(-g.tail_arm_m), unit="M")
    # Structural x points aft: the reference point 0.03 m ahead of the CG is at x = -0.03 m.
    _location(metrics, "AERORP", -g.ref_point_forward_of_cg_m)
    _location(metrics, "VRP", 0.0)


def _mass_balance(root: etree._Element, m: Section) -> None:
    mb = _el(root, "mass_balance")
    _el(mb, "ixx", _num(m.ixx_kgm2), unit="KG*M2")
    _el(mb, "iyy", _num(m.iyy_kgm2), unit="KG*M2")
    _el(mb, "izz", _num(m.izz_kgm2), unit="KG*M2")
    _el(mb, "emptywt", _num(m.mass_kg), unit="KG")
    _location(mb, "CG", 0.0)
    # Weightless until an uncertain airframe sets them (jsbsim_mxs.aero.airframe).
    for name in POINT_MASS_NAMES:
        pm = _el(mb, "pointmass", name=name)
        _el(pm, "weight", "0", unit="KG")
        _location(pm, None, 0.0)


def _propulsion(root: etree._Element) -> None:
    """No ground reactions; the zero-power engine that gives JSBSim's trim a throttle."""
    _el(root, "ground_reactions")
    propulsion = _el(root, "propulsion")
    engine = _el(propulsion, "engine", file=ENGINE)
    thruster = _el(engine, "thruster", file=THRUSTER)
    _location(thruster, None, 0.0)
    orient = _el(thruster, "orient", unit="DEG")
    for axis in ("roll", "pitch", "yaw"):
        _el(orient, axis, "0")


def _thrust_force(ext: etree._Element, model: ReferenceModel) -> None:
    """The thrust fit as an external body-x force through the CG, tabulated over throttle and
    airspeed."""
    force = _el(ext, "force", name="thrust", frame="BODY")
    fn = _el(force, "function", name="propulsion/mxs/thrust-lbf")
    _el(fn, "description", "Thrust fit T(throttle, airspeed), tabulated in N, along body x "
                           "through the centre of mass")
    prod = _el(fn, "product")
    _val(prod, N_TO_LBF)
    _prop(prod, SCALE_PROPERTIES["thrust"][0])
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


def _air_data_functions(aero: etree._Element, fits: Fits) -> None:
    """Airspeed in m/s and the dynamic pressure of the model's constant air density."""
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


def _coefficient_functions(aero: etree._Element, t: Tables) -> None:
    """The wing's lift and drag and the static pitching moment, tabulated over alpha."""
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


def _tail_functions(aero: etree._Element, g: Section, t: Tables) -> None:
    """The tail's angle, with downwash and setting, with and without the pitch-rate velocity,
    and its normal-force coefficient at each (their difference is the pitch damping)."""
    fn = _el(aero, "function", name="aero/mxs/alpha-tail-rad")
    _el(fn, "description", "Tail angle: alpha - downwash 2 CL_w/(pi AR) + tail setting")
    s = _el(fn, "sum")
    _prop(s, ALPHA)
    p = _el(s, "product")
    _val(p, -2.0 / (math.pi * g.downwash_aspect_ratio))
    _prop(p, "aero/mxs/cl-wing")
    _val(s, math.radians(g.tail_setting_deg))

    fn = _el(aero, "function", name="aero/mxs/alpha-q-rad")
    _el(fn, "description", "Tail angle with the pitch-rate velocity -q x_t added (wraps at pi)")
    at2 = _el(fn, "atan2")
    num = _el(at2, "difference")
    p = _el(num, "product")
    _prop(p, "velocities/vt-fps")
    _prop(_el(p, "sin"), "aero/mxs/alpha-tail-rad")
    p = _el(num, "product")
    _prop(p, PITCH_RATE_AERO)
    _val(p, g.tail_arm_m / FT)
    p = _el(at2, "product")
    _prop(p, "velocities/vt-fps")
    _prop(_el(p, "cos"), "aero/mxs/alpha-tail-rad")

    for name, var in (("aero/mxs/tail-normal-q", "aero/mxs/alpha-q-rad"),
                      ("aero/mxs/tail-normal-static", "aero/mxs/alpha-tail-rad")):
        fn = _el(aero, "function", name=name)
        _el(fn, "description", f"CL_t cos a + CD_t sin a at a = {var}")
        _table_1d(fn, var, t.tail, t.tail_normal)


def _elevator_functions(aero: etree._Element, fits: Fits) -> None:
    """The elevator term's airspeed V_e (pinned or clamped, by the fits' mode) and its cubic."""
    e = fits.elevator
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


def _longitudinal_axes(aero: etree._Element, g: Section) -> None:
    """LIFT, DRAG and PITCH: qbar S times the coefficients, each times its airframe scale."""
    def axis(name: str, *functions: tuple[str, str, Callable[[etree._Element], None]]) -> None:
        ax = _el(aero, "axis", name=name)
        for fname, desc, body in functions:
            fn = _el(ax, "function", name=fname)
            _el(fn, "description", desc)
            body(_el(fn, "product"))

    def qbar_s(p: etree._Element) -> None:
        _prop(p, "aero/mxs/qbar-psf")
        _prop(p, "metrics/Sw-sqft")

    def scale(p: etree._Element, term: str) -> None:
        _prop(p, SCALE_PROPERTIES[term][0])  # 1 unless the airframe is uncertain: exact

    axis("LIFT", ("aero/force/mxs/lift", "Wing lift",
                  lambda p: (qbar_s(p), _prop(p, "aero/mxs/cl-wing"), scale(p, "lift"))))
    axis("DRAG", ("aero/force/mxs/drag", "Wing drag",
                  lambda p: (qbar_s(p), _prop(p, "aero/mxs/cd-wing"), scale(p, "drag"))))

    def damping(p: etree._Element) -> None:
        _prop(p, "aero/mxs/qbar-psf")
        _val(p, g.tail_arm_m / FT * g.tail_area_m2 / FT**2)
        d = _el(p, "difference")
        _prop(d, "aero/mxs/tail-normal-q")
        _prop(d, "aero/mxs/tail-normal-static")
        scale(p, "pitch_damping")

    axis("PITCH",
         ("aero/moment/mxs/static", "Static tail moment about the reference point",
          lambda p: (qbar_s(p), _prop(p, "metrics/cbarw-ft"), _prop(p, "aero/mxs/cm-static"),
                     scale(p, "pitching_moment"))),
         ("aero/moment/mxs/elevator", "Elevator moment",
          lambda p: (qbar_s(p), _prop(p, "metrics/cbarw-ft"), _prop(p, "aero/mxs/dcm-elevator"),
                     scale(p, "elevator"))),
         ("aero/moment/mxs/pitch-rate", "Pitch-rate tail moment, free-stream qbar", damping))


def _lateral_axes(aero: etree._Element) -> None:
    """ROLL and YAW: the moments the lateral functions compute, in lbf ft."""
    for name, fn_name, desc in (
            ("ROLL", "aero/moment/mxs/roll", "Rolling moment about the reference point"),
            ("YAW", "aero/moment/mxs/yaw", "Yawing moment about the reference point")):
        fn = _el(_el(aero, "axis", name=name), "function", name=fn_name)
        _el(fn, "description", desc + " (lbf ft)")
        _prop(fn, f"aero/mxs/{name.lower()}-moment-lbfft")


# --- lateral-directional aerodynamics ------------------------------------------------------
U_AIR, V_AIR, W_AIR = "velocities/u-aero-fps", "velocities/v-aero-fps", "velocities/w-aero-fps"
P_AIR, R_AIR = "velocities/p-aero-rad_sec", "velocities/r-aero-rad_sec"
LATERAL_ACTIVE = "aero/mxs/lateral-active"
#: Factors on the rate terms (jsbsim_mxs.aero.lateral.RateScales), 1 unless a study sets them.
WING_RATES_SCALE = "aero/mxs/scale/wing-rates"
FIN_RATES_SCALE = "aero/mxs/scale/fin-rates"


#: A JSBSim function tree: a number is a <value>, a string a <property>, a callable writes its
#: own element (a table), and (tag, *children) an element of that tag.
Expr = float | str | Callable[[etree._Element], None] | tuple


def _x(parent: etree._Element, e: Expr) -> None:
    if isinstance(e, int | float):
        _val(parent, e)
    elif isinstance(e, str):
        _prop(parent, e)
    elif callable(e):
        e(parent)
    else:
        el = _el(parent, e[0])
        for child in e[1:]:
            _x(el, child)


def _define(aero: etree._Element, name: str, desc: str, e: Expr) -> None:
    _x(_fn(aero, name, desc), e)


def _sq(e: Expr) -> tuple:
    return ("product", e, e)


def _table(var: str, xs: np.ndarray, ys: np.ndarray) -> Callable[[etree._Element], None]:
    return lambda parent: _table_1d(parent, var, xs, ys)


def _fn(aero: etree._Element, name: str, desc: str) -> etree._Element:
    fn = _el(aero, "function", name=name)
    _el(fn, "description", desc)
    return fn


def _gain(aero: etree._Element, name: str, gain: float, ref: float) -> None:
    """1 + gain (V_c - V_ref) = (1 - gain V_ref) + gain V_c, V_c the clamped airspeed."""
    _define(aero, name, f"Control gain 1 + {_num(gain)} (V_c - {ref:g}), V_c clamped airspeed",
            ("sum", 1.0 - gain * ref, ("product", gain, "aero/mxs/control-airspeed-mps")))


def _lateral_side_force(ext: etree._Element, fits: Fits) -> None:
    """The lateral side force: a body-axis force at the aerodynamic reference point."""
    force = _el(ext, "force", name="side", frame="BODY")
    fn = _el(force, "function", name="aero/mxs/side-force-applied-lbf")
    _el(fn, "description", "Lateral side force along body y at the reference point (lbf)")
    _prop(fn, "aero/mxs/side-force-lbf")
    loc = _el(force, "location", unit="M")
    for axis_name, v in (("x", -fits.geometry.ref_point_forward_of_cg_m), ("y", 0.0),
                         ("z", 0.0)):
        _el(loc, axis_name, _num(v))
    direction = _el(force, "direction")
    for axis_name, v in (("x", "0"), ("y", "1"), ("z", "0")):
        _el(direction, axis_name, v)


def _lateral_flow(aero: etree._Element, lat: LateralModel, t: LateralTables) -> None:
    """The flow's shape factors: forward flow, the wing's stall, the fin's wake, control gains."""
    P = lat.p
    _define(aero, "aero/mxs/forward-flow", "H(u/V, 0, k): 1 with the air from ahead, 0 from "
            "behind; u/V = cos(alpha) cos(beta)",
            ("quotient", 1.0, ("sum", 1.0, ("exp", ("product", -2.0 * P.flow_reversal_sharpness,
                                                     ("cos", ALPHA), ("cos", BETA))))))
    _define(aero, "aero/mxs/wing-stalled", "1 - the wing's attached-flow window of MODEL.md",
            _table(ALPHA, t.alpha_stalled, t.stalled))
    _define(aero, "aero/mxs/fin-wake", "Fin dynamic-pressure factor: 1 - loss x stalled x "
            "cos^2 beta x forward-flow",
            ("sum", 1.0, ("product", -P.fin_wake_loss, "aero/mxs/wing-stalled", ("cos", BETA),
                          ("cos", BETA), "aero/mxs/forward-flow")))
    _define(aero, "aero/mxs/control-airspeed-mps", "Airspeed clamped into the tunnel's "
            f"{P.control_speed_min_mps:g}..{P.control_speed_max_mps:g} m/s for the control gains",
            ("max", P.control_speed_min_mps,
             ("min", P.control_speed_max_mps, "aero/mxs/airspeed-mps")))
    _gain(aero, "aero/mxs/rudder-gain", P.rudder_speed_gain, P.control_speed_ref_mps)
    _gain(aero, "aero/mxs/aileron-gain", P.aileron_speed_gain, P.control_speed_ref_mps)


def _lateral_fin(aero: etree._Element, lat: LateralModel, t: LateralTables,
                 half_rho_s: float) -> None:
    """The fin: its side velocity (the body's and the rotation's), angle, curve and force."""
    P = lat.p
    fin_side = "aero/mxs/fin-side-fps"
    _define(aero, fin_side, "Side velocity at the fin: v + scale (h p - l r), h its height, l "
            "its arm behind the centre of mass (fps)",
            ("sum", V_AIR, ("product", FIN_RATES_SCALE,
                            ("sum", ("product", P.fin_height_m / FT, P_AIR),
                             ("product", -lat.fin_arm_cg / FT, R_AIR)))))
    ff, angle = "aero/mxs/forward-flow", "aero/mxs/fin-angle-rad"
    _define(aero, angle, "Fin angle atan2(-fin side velocity, |u|) + tau gain rudder "
            "(2 forward-flow - 1)",
            ("sum", ("atan2", ("product", -1.0, fin_side), ("abs", U_AIR)),
             ("product", P.rudder_tau, "aero/mxs/rudder-gain", RUDDER,
              ("sum", -1.0, ("product", 2.0, ff)))))
    _define(aero, "aero/mxs/fin-forward", "Fin normal-force curve, forward flow (on S_w)",
            _table(angle, t.fin_angle, t.fin_forward))
    _define(aero, "aero/mxs/fin-curve", "forward-flow x fin-forward + (1 - forward-flow) x "
            "flat plate sin(fin angle)",
            ("sum", ("product", ff, "aero/mxs/fin-forward"),
             ("product", ("difference", 1.0, ff), P.fin_flat_plate, ("sin", angle))))
    _define(aero, "aero/mxs/fin-force-lbf", "Fin side force 1/2 rho (u^2 + fin side velocity^2) "
            "S fin-wake fin-curve (lbf)",
            ("product", half_rho_s, ("sum", _sq(U_AIR), _sq(fin_side)), "aero/mxs/fin-wake",
             "aero/mxs/fin-curve"))


def _lateral_body_aileron(aero: etree._Element, t: LateralTables, half_rho_s: float) -> None:
    """The wing-body's slender-body and cross-flow velocities, and the aileron's input."""
    _define(aero, "aero/mxs/slender-fps2", "u v (slender-body term)", ("product", U_AIR, V_AIR))
    _define(aero, "aero/mxs/crossflow-fps2", "v sqrt(v^2 + w^2) (cross-flow term)",
            ("product", V_AIR, ("pow", ("sum", _sq(V_AIR), _sq(W_AIR)), 0.5)))
    _define(aero, "aero/mxs/aileron-lbf", "Aileron input 1/2 rho V sqrt(u^2 + w^2) S gain "
            "G(aileron) effectiveness(alpha) (lbf)",
            ("product", half_rho_s, "velocities/vt-fps",
             ("pow", ("sum", _sq(U_AIR), _sq(W_AIR)), 0.5), "aero/mxs/aileron-gain",
             _table(AILERON, t.aileron, t.saturation),
             _table(ALPHA, t.alpha_aileron, t.aileron_alpha)))


def _wing_strips(aero: etree._Element, lat: LateralModel, t: LateralTables,
                 half_rho: float) -> tuple[Expr, Expr]:
    """jsbsim_mxs.aero.strips: each strip's velocity, angle, normal and axial loads; returns
    the wing's rate rolling and yawing moments (lbf ft) as expressions for the axis sums."""
    ws = lat.strips
    kp, kr = "aero/mxs/strip/kappa-p", "aero/mxs/strip/kappa-r"
    _define(aero, "aero/mxs/strip/kappa", "Lifting-line factor 1 / (1 + max(CL_w', 0)/(pi A)), "
            "faded to 1 with cos^2 beta: 1 - (1 - kappa(alpha)) cos^2 beta",
            ("difference", 1.0, ("product", ("difference", 1.0, _table(
                ALPHA, t.alpha_kappa, t.kappa)), ("cos", BETA), ("cos", BETA))))
    for name, rate in ((kp, P_AIR), (kr, R_AIR)):
        _define(aero, name, f"kappa x {rate}", ("product", "aero/mxs/strip/kappa", rate))
    roll, yaw = [], []
    for i, (y_m, w_m) in enumerate(zip(ws.y, ws.weight, strict=True), start=1):
        loads = {}
        for side, y in (("r", y_m / FT), ("l", -y_m / FT)):
            s = f"aero/mxs/strip/{side}{i}"
            _define(aero, f"{s}-u-fps", f"Strip at y = {_num(y * FT)} m: u - kappa r y",
                    ("sum", U_AIR, ("product", -y, kr)))
            _define(aero, f"{s}-w-fps", "w + kappa p y", ("sum", W_AIR, ("product", y, kp)))
            _define(aero, f"{s}-alpha-rad", "The strip's angle of attack",
                    ("atan2", f"{s}-w-fps", f"{s}-u-fps"))
            q2 = ("sum", _sq(f"{s}-u-fps"), _sq(f"{s}-w-fps"))
            for load, xs, ys in (("normal", t.alpha_normal, t.normal),
                                 ("axial", t.alpha_axial, t.axial)):
                _define(aero, f"{s}-{load}-fps2", f"(u_s^2 + w_s^2) C_{load[0].upper()}(alpha_s)",
                        ("product", q2, _table(f"{s}-alpha-rad", xs, ys)))
                loads[side, load] = f"{s}-{load}-fps2"
        wy = half_rho * (ws.chord / FT) * (w_m / FT) * (y_m / FT)  # 1/2 rho c W_i y_i
        roll.append(("product", -wy, ("difference", loads["r", "normal"], loads["l", "normal"])))
        yaw.append(("product", wy, ("difference", loads["r", "axial"], loads["l", "axial"])))
    return (("product", WING_RATES_SCALE, ("sum", *roll)),
            ("product", WING_RATES_SCALE, ("sum", *yaw)))


def _lateral_functions(aero: etree._Element, fits: Fits, lat: LateralModel,
                       t: LateralTables) -> None:
    """jsbsim_mxs.aero.lateral.LateralModel.loads as JSBSim functions (lbf, lbf ft, fps, slug)."""
    P = lat.p
    for name in (WING_RATES_SCALE, FIN_RATES_SCALE):  # 1: the model (RateScales)
        _el(aero, "property", name, value="1")
    first = len(aero)
    _define(aero, LATERAL_ACTIVE, f"1 unless {LATERAL_ON} is 0 or the flight is exactly "
            "symmetric (no side velocity, roll or yaw rate, aileron or rudder): every lateral "
            "term is then exactly 0, and the functions below skip their work",
            ("product", LATERAL_ON, ("gt", ("sum", *(("abs", n) for n in (
                V_AIR, P_AIR, R_AIR, AILERON, RUDDER))), 0.0)))
    half_rho = 0.5 * fits.environment.air_density_kgm3 * FT**3 / SLUG
    s_ft2 = fits.geometry.wing_area_m2 / FT**2
    b_ft = P.span_m / FT
    _lateral_flow(aero, lat, t)
    _lateral_fin(aero, lat, t, half_rho * s_ft2)
    _lateral_body_aileron(aero, t, half_rho * s_ft2)
    wing_roll, wing_yaw = _wing_strips(aero, lat, t, half_rho)
    _define(aero, "aero/mxs/rate-lbf-s", "1/2 rho V S b/2: times a rate derivative and a body "
            "rate (rad/s) gives lbf", ("product", half_rho * s_ft2 * 0.5 * b_ft,
                                       "velocities/vt-fps"))

    def body(c_slender: float, c_cross: float, scale: float) -> tuple:
        return ("product", half_rho * s_ft2 * scale,
                ("sum", ("product", c_slender, "aero/mxs/slender-fps2"),
                 ("product", c_cross, "aero/mxs/crossflow-fps2")))

    def aileron(c0: float, c_alpha: float, scale: float) -> tuple:
        return ("product", "aero/mxs/aileron-lbf", scale,
                ("sum", c0, ("product", c_alpha, ("sin", ALPHA))))

    fin = "aero/mxs/fin-force-lbf"
    tail = ("product", "aero/mxs/rate-lbf-s", b_ft * lat.clp_tail, P_AIR)
    for name, desc, terms in (
            ("aero/mxs/side-force-lbf", "Lateral side force (lbf), body y",
             (fin, body(P.cy_slender, P.cy_crossflow, 1.0),
              aileron(P.aileron_cy, P.aileron_cy_alpha, 1.0))),
            ("aero/mxs/roll-moment-lbfft", "Rolling moment (lbf ft), reference point",
             (("product", P.fin_height_m / FT, fin), body(P.cl_slender, P.cl_crossflow, b_ft),
              aileron(P.aileron_cl, 0.0, b_ft), tail, wing_roll)),
            ("aero/mxs/yaw-moment-lbfft", "Yawing moment (lbf ft), reference point",
             (("product", -P.fin_arm_m / FT, fin), body(P.cn_slender, P.cn_crossflow, b_ft),
              aileron(P.aileron_cn, P.aileron_cn_alpha, b_ft), wing_yaw))):
        _define(aero, name, f"{desc}: fin + wing-body + aileron (+ rates: tailplane, wing "
                "strips)", ("sum", *terms))
    # Gate every lateral function but the gate: ifthen(active, body, 0). Exactly symmetric
    # flight (all of the published longitudinal flights) then costs one comparison per frame.
    for fn in list(aero)[first + 1:]:
        body_el = fn[1]
        fn.remove(body_el)
        gate = _el(fn, "ifthen")
        _prop(gate, LATERAL_ACTIVE)
        gate.append(body_el)
        _val(gate, 0.0)


def _surface_channel(fcs: etree._Element, channel: str, surface: str, cmd: str,
                     norm_inputs: tuple[str, str], norm_gain: float, output: str) -> None:
    """Command (+ JSBSim's normalised commands x gain) -> optional servo -> surface position."""
    ch = _el(fcs, "channel", name=channel)
    norm = _el(ch, "summer", name=f"fcs/mxs/{surface}-norm-sum")
    for name in norm_inputs:
        _el(norm, "input", name)
    gain = _el(ch, "pure_gain", name=f"fcs/mxs/{surface}-norm-rad")
    _el(gain, "input", f"fcs/mxs/{surface}-norm-sum")
    _el(gain, "gain", _num(norm_gain))
    total = _el(ch, "summer", name=f"fcs/mxs/{surface}-demand-rad")
    _el(total, "input", cmd)
    _el(total, "input", f"fcs/mxs/{surface}-norm-rad")
    servo = _el(ch, "actuator", name=f"fcs/mxs/{surface}-servo-rad")
    _el(servo, "input", f"fcs/mxs/{surface}-demand-rad")
    _el(servo, "lag", _num(1.0 / SERVO_TIME_CONSTANT_S))
    _el(servo, "rate_limit", _num(math.radians(SERVO_RATE_LIMIT_DPS)))
    switch = _el(ch, "switch", name=f"fcs/mxs/{surface}-switch")
    _el(switch, "default", value=f"fcs/mxs/{surface}-demand-rad")
    _el(switch, "test", f"{ACTUATOR_SWITCH} == 1", logic="AND",
        value=f"fcs/mxs/{surface}-servo-rad")
    _el(switch, "output", output)


def _flight_control(root: etree._Element, limit_rad: float,
                    lateral_limits_rad: tuple[float, float] | None = None) -> None:
    """Commands -> (optional servo) -> surface positions. With the servo off and JSBSim's norm
    commands at zero, every stage passes its input through unchanged, to the last bit.

    The aileron and rudder (6-DoF aircraft) go the same way. JSBSim's normalised aileron and
    rudder commands have the model's signs already (+1: roll right, rudder trailing edge left),
    so they scale by +limit; the elevator's is opposite and scales by -limit.
    """
    fcs = _el(root, "flight_control", name="mxs2")
    commands = (ELEVATOR_CMD, ACTUATOR_SWITCH)  # THROTTLE_CMD: the engine's, made by JSBSim
    if lateral_limits_rad is not None:
        commands += (AILERON_CMD, RUDDER_CMD)
    for name in commands:
        _el(fcs, "property", name, value="0")
    for name, _ in SCALE_PROPERTIES.values():
        _el(fcs, "property", name, value="1")
    if lateral_limits_rad is not None:
        _el(fcs, "property", LATERAL_ON, value="1")
    _surface_channel(fcs, "Pitch", "elevator", ELEVATOR_CMD,
                     ("fcs/elevator-cmd-norm", "fcs/pitch-trim-cmd-norm"), -limit_rad, ELEVATOR)
    thr = _el(_el(fcs, "channel", name="Throttle"), "pure_gain", name="fcs/mxs/throttle-pass")
    _el(thr, "input", THROTTLE_CMD)
    _el(thr, "gain", "1")
    _el(thr, "output", THROTTLE)
    if lateral_limits_rad is not None:
        a_lim, r_lim = lateral_limits_rad
        _surface_channel(fcs, "Roll", "aileron", AILERON_CMD,
                         ("fcs/aileron-cmd-norm", "fcs/roll-trim-cmd-norm"), a_lim, AILERON)
        _surface_channel(fcs, "Yaw", "rudder", RUDDER_CMD,
                         ("fcs/rudder-cmd-norm", "fcs/yaw-trim-cmd-norm"), r_lim, RUDDER)
    _el(root, "system", file=autopilot_xml.SYSTEM_NAME)  # the autopilot: inert unless engaged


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
#: Scenarios of the 6-DoF aircraft (written when the fits file has a [lateral] table): events
#: (time, {control property: deg}), elevator and throttle held at the published trim.
LATERAL_SCENARIOS = {
    "mxs2_aileron_roll": ("Aileron roll: full right aileron (+30 deg) from 1 s for 1.07 s, one "
                          "roll to the right, then centred", 5.0,
                          [(1.0, {AILERON_CMD: 30.0}), (2.07, {AILERON_CMD: 0.0})]),
    "mxs2_rudder_doublet": ("Rudder doublet: +10 deg then -10 deg for 0.5 s each from 1 s, "
                            "then centred: the Dutch roll", 6.0,
                            [(1.0, {RUDDER_CMD: 10.0}), (1.5, {RUDDER_CMD: -10.0}),
                             (2.0, {RUDDER_CMD: 0.0})]),
}
_OUTPUT = ("position/from-start-neu-n-ft", "position/h-sl-ft", "velocities/u-fps",
           "velocities/w-fps", "velocities/q-rad_sec", "attitude/theta-rad", "aero/alpha-rad",
           "velocities/vt-fps", ELEVATOR, THROTTLE)
_LATERAL_OUTPUT = ("position/from-start-neu-e-ft", "velocities/v-fps", "velocities/p-rad_sec",
                   "velocities/r-rad_sec", "attitude/phi-rad", "attitude/psi-rad",
                   "aero/beta-rad", AILERON, RUDDER)


def scenario_names(fits: Fits) -> list[str]:
    return [*SCENARIOS, *(LATERAL_SCENARIOS if fits.has_lateral else ())]


def _run_note(name: str, rate: float) -> str:
    """How to fly a scenario so that its CSV goes to a folder of the user's, not the root."""
    return (f"Run with: jsbsim-mxs scenario {name} --out DIR; or from the repository root: "
            f"jsbsim --root=. --script=scripts/{name}.xml --simulation-rate={rate:g} "
            f"--outputpath=DIR (an existing folder; writes DIR/{name}.csv).")


def script_xml(fits: Fits, name: str) -> bytes:
    """A runscript flown by the stock `jsbsim` command from the repository root."""
    lateral = name in LATERAL_SCENARIOS
    desc, end, events = LATERAL_SCENARIOS[name] if lateral else SCENARIOS[name]
    trim = fits.published_trim(15.0)
    root = etree.Element("runscript", name=name)
    root.append(etree.Comment(_header(fits, desc)))
    rate = 1 / physics.JSBSIM_DT
    _el(root, "description", f"{desc}. {_run_note(name, rate)} "
        "Elevator is positive trailing edge up (nose up)."
        + (" Aileron positive rolls right wing down; rudder positive yaws nose left."
           if lateral else ""))
    _el(root, "use", aircraft=fits.name, initialize="published_15ms")
    run = _el(root, "run", start="0", end=_num(end), dt=_num(physics.JSBSIM_DT))
    for prop, v in physics.INTEGRATORS.items():
        _el(run, "property", prop, value=str(v))
    eta0 = math.radians(trim.elevator_deg)
    _el(run, "property", ELEVATOR_CMD, value=_num(eta0))
    _el(run, "property", THROTTLE_CMD, value=_num(trim.throttle))
    for i, (time, *change) in enumerate(events):
        ev = _el(run, "event", name=f"step {i + 1}")
        _el(ev, "condition", f"simulation/sim-time-sec ge {_num(time)}")
        if lateral:
            for prop, deg in change[0].items():
                _el(ev, "set", name=prop, value=_num(math.radians(deg)))
            continue
        d_eta_deg, eta_deg = change
        if eta_deg is not None:  # absolute elevator with full throttle
            _el(ev, "set", name=ELEVATOR_CMD, value=_num(math.radians(eta_deg)))
            _el(ev, "set", name=THROTTLE_CMD, value="1")
        else:
            _el(ev, "set", name=ELEVATOR_CMD, value=_num(eta0 + math.radians(d_eta_deg)))
    out = _el(root, "output", name=f"{name}.csv", type="CSV", rate="100")
    for prop in (*_OUTPUT, *(_LATERAL_OUTPUT if lateral else ())):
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
    _el(root, "description", f"{desc}. {_run_note(name, rate)}")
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


#: JSBSim's own full trim (simulation/do_simple_trim = 1) at the published 15 m/s start, then
#: the trimmed flight held: the stock `jsbsim` command finds alpha, pitch trim and throttle.
TRIM_SCENARIO = "mxs2_trim"
TRIM_OUTPUT = ("aero/alpha-deg", ELEVATOR, THROTTLE_CMD, "fcs/pitch-trim-cmd-norm",
               "velocities/vt-fps", "position/h-sl-ft", "accelerations/udot-ft_sec2",
               "accelerations/wdot-ft_sec2", "accelerations/qdot-rad_sec2")


def trim_script_xml(fits: Fits) -> bytes:
    """A runscript in which JSBSim's own trim trims the aircraft at 15 m/s, level."""
    name = TRIM_SCENARIO
    desc = ("JSBSim's own full trim (do_simple_trim 1) in level flight at 15 m/s from the "
            "published start, with the controls at zero: it moves alpha, the pitch trim "
            "(fcs/pitch-trim-cmd-norm, +1 = 30 deg trailing edge down) and the throttle of the "
            "aircraft's zero-thrust trim engine, which the thrust fit reads; then 5 s of the "
            "trimmed flight")
    root = etree.Element("runscript", name=name)
    root.append(etree.Comment(_header(fits, desc)))
    rate = 1 / physics.JSBSIM_DT
    _el(root, "description", f"{desc}. Run from the repository root with: jsbsim --root=. "
        f"--script=scripts/{name}.xml --simulation-rate={rate:g} (writes {name}.csv; the "
        "trim's report goes to the terminal).")
    _el(root, "use", aircraft=fits.name, initialize="published_15ms")
    run = _el(root, "run", start="0", end="5", dt=_num(physics.JSBSIM_DT))
    for prop, v in physics.INTEGRATORS.items():
        _el(run, "property", prop, value=str(v))
    ev = _el(run, "event", name="trim")
    _el(ev, "condition", "simulation/sim-time-sec ge 0")
    _el(ev, "set", name="simulation/do_simple_trim", value="1")
    notify = _el(ev, "notify")
    for prop in ("aero/alpha-deg", "fcs/pitch-trim-cmd-norm", THROTTLE_CMD, ELEVATOR):
        _el(notify, "property", prop)
    out = _el(root, "output", name=f"{name}.csv", type="CSV", rate="100")
    for prop in TRIM_OUTPUT:
        _el(out, "property", prop)
    return _serialise(root)


def engine_files() -> dict[str, bytes]:
    """The trim's engine (see ENGINE): 0 W, so 0 thrust, on a thruster that passes it on."""
    engine = etree.Element("electric_engine", name=ENGINE)
    engine.append(etree.Comment(" No power, no thrust: the throttle for JSBSim's trim; the "
                                "thrust is the external force of the aircraft file. "))
    _el(engine, "power", "0", unit="WATTS")
    thruster = etree.Element("direct", name=THRUSTER)
    thruster.append(etree.Comment(" Thrust = the engine's output: 0. "))
    return {ENGINE: _serialise(engine), THRUSTER: _serialise(thruster)}


def generated_files(fits: Fits, root: Path) -> dict[Path, bytes]:
    """Every file the generator owns, path -> content."""
    craft = root / "aircraft" / fits.name
    tables = build_tables(ReferenceModel(fits))
    files = {craft / f"{fits.name}.xml": aircraft_xml(fits, tables)}
    if fits.has_lateral:
        files[craft / f"{fits.name}{LONGITUDINAL_BUILD}.xml"] = aircraft_xml(
            fits.without_lateral(), tables, build_of=f"{fits.name}.xml")
    files |= {
        craft / "published_15ms.xml": init_xml(fits, "published_15ms"),
        craft / "published_15ms_30m.xml": init_xml(fits, "published_15ms_30m",
                                                   altitude_m=WIND_HEIGHT_M),
    }
    for name, content in engine_files().items():
        files[craft / "Engines" / f"{name}.xml"] = content
    for name in scenario_names(fits):
        files[root / "scripts" / f"{name}.xml"] = script_xml(fits, name)
    files[root / "scripts" / f"{WIND_SCENARIO}.xml"] = wind_script_xml(fits)
    files[root / "scripts" / f"{TRIM_SCENARIO}.xml"] = trim_script_xml(fits)
    return files | autopilot_xml.generated_files(fits, root)


def obsolete_files(fits: Fits, root: Path) -> list[Path]:
    """Files the generator owns that `fits` must not leave behind: without a lateral table, a
    longitudinal build from an earlier 6-DoF aircraft (MXS-v0 would load it, not the new file)."""
    if fits.has_lateral:
        return []
    return [root / "aircraft" / fits.name / f"{fits.name}{LONGITUDINAL_BUILD}.xml"]


def digest(content: bytes) -> str:
    return hashlib.sha256(content).hexdigest()[:12]
