"""The one place that talks to JSBSim: load the MXS2 once, reset, set controls, step, read state.

`Simulator.step` advances one 0.01 s control step (several JSBSim frames) with the controls
held. `Simulator.reset` also puts the episode's wind (`jsbsim_mxs.aero.wind.Wind`) into JSBSim's
own atmosphere model: the start velocities are air-relative, so the aircraft starts at the same
airspeed and angle of attack whatever the wind. The state is MODEL.md's 13-vector in SI units:
world north-east-down position from the start, body velocities (ground-relative), the
world-to-body quaternion (qi, qj, qk, qw) and body rates. JSBSim's Euler pitch stops at
+-90 deg, so the wrapper follows a continuous (unwrapped) pitch through loops and builds the
quaternion from it, which keeps the quaternion continuous as an integrated one would be.

Length: one room by design, every JSBSim property the package reads or writes in one class
(loading, the start, wind, gusts and turbulence, the airframe, controls, state), as short
methods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import jsbsim
import numpy as np

from ..aero import physics
from ..aero.airframe import NOMINAL, POINT_MASS_ARM_M, SCALE_PROPERTIES, Airframe
from ..aero.wind import CALM, SEVERITIES, TURB_TYPE, Gust, Wind
from ..paths import AIRCRAFT, LONGITUDINAL_BUILD, jsbsim_root

FT = 0.3048
LBF = 4.4482216152605
SLUG_KG = 14.59390294
STATE_NAMES = ("x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw", "p", "q", "r")
ELEVATOR = "fcs/mxs/elevator-cmd-rad"  # commands; the FCS drives the surfaces from them
THROTTLE = "fcs/throttle-cmd-norm"
ACTUATOR = "fcs/mxs/actuator-on"
AILERON = "fcs/mxs/aileron-cmd-rad"    # 6-DoF aircraft only
RUDDER = "fcs/mxs/rudder-cmd-rad"
LATERAL_ON = "fcs/mxs/lateral-on"      # 1: the lateral aerodynamics act (the aircraft's default)

_READ = {
    "x": "position/from-start-neu-n-ft", "y": "position/from-start-neu-e-ft",
    "h": "position/h-sl-ft", "u": "velocities/u-fps", "v": "velocities/v-fps",
    "w": "velocities/w-fps", "p": "velocities/p-rad_sec", "q": "velocities/q-rad_sec",
    "r": "velocities/r-rad_sec", "theta": "attitude/theta-rad", "psi": "attitude/psi-rad",
    "alpha": "aero/alpha-rad", "vt": "velocities/vt-fps", "phi": "attitude/phi-rad",
    "u_air": "velocities/u-aero-fps", "v_air": "velocities/v-aero-fps",
    "w_air": "velocities/w-aero-fps", "beta": "aero/beta-rad",
    "wind_n": "atmosphere/total-wind-north-fps", "wind_d": "atmosphere/total-wind-down-fps",
}
# FGWinds inputs. The steady wind goes into JSBSim's "gust" vector (atmosphere/gust-*-fps),
# which, unlike atmosphere/wind-*-fps, is not replaced by the initial condition's wind at
# run_ic (the initial condition cannot hold a vertical wind).
_WIND_IN = ("atmosphere/gust-north-fps", "atmosphere/gust-down-fps")
_COSINE = "atmosphere/cosine-gust/"
_EAST_GUST, _SIDE_AIR = "atmosphere/gust-east-fps", "velocities/v-aero-fps"

# Which flights this simulator flies: raised whenever a change alters a trajectory on purpose
# (tests/test_flights_stable.py records them), so results cached from an earlier revision
# (a run's robustness.json) are flown again rather than reused. 2: MXS-v0 planar in turbulence.
FLIGHTS_REVISION = 2
_TURB = ("atmosphere/turb-type", "atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps",
         "atmosphere/turbulence/milspec/severity")
_GUST_FRAME_NED = 3  # FGWinds::gfLocal
_KG_TO_LBS = 1.0 / 0.45359237
_M_TO_IN = 1.0 / 0.0254
_MASS = ("inertia/mass-slugs", "inertia/iyy-slugs_ft2")


class SimulationError(RuntimeError):
    """JSBSim could not load or initialise the aircraft."""


@dataclass(frozen=True)
class Start:
    """A start state (SI, radians). Position is relative to the start, heading north.

    The longitudinal fields come first; the lateral ones (side velocity, roll and yaw rates,
    bank angle, aileron and rudder) default to zero and need the 6-DoF aircraft.
    """

    u: float
    w: float
    theta: float
    q: float = 0.0
    elevator: float = 0.0
    throttle: float = 0.0
    v: float = 0.0
    p: float = 0.0
    r: float = 0.0
    phi: float = 0.0
    aileron: float = 0.0
    rudder: float = 0.0

    @property
    def lateral(self) -> bool:
        return any(x != 0.0 for x in (self.v, self.p, self.r, self.phi, self.aileron,
                                      self.rudder))




def wrap(angle: float) -> float:
    """Wrap into (-pi, pi]."""
    a = math.fmod(angle + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi


def _silence() -> None:
    jsbsim.FGJSBBase().debug_lvl = 0


class Simulator:
    """The MXS2 in JSBSim, stepped at the agent's 0.01 s control rate."""

    def __init__(self, root: str | Path | None = None, aircraft: str = AIRCRAFT,
                 frames_per_step: int = physics.FRAMES_PER_STEP,
                 integrators: dict[str, int] | None = None,
                 six_dof: bool = False, planar: bool | None = None) -> None:
        """`six_dof`: fly the 6-DoF aircraft with its lateral aerodynamics on, and give the
        state's quaternion of the full attitude. Otherwise (MXS-v0) it loads the aircraft's
        longitudinal build where there is one (`<aircraft>_longitudinal.xml`, which flies the
        6-DoF file with its lateral aerodynamics switched off bit for bit, turbulence too), and
        the quaternion is built from the continuous longitudinal pitch.
        `planar` (default: on for the longitudinal aircraft, off for the 6-DoF one): in
        turbulence, every frame, move the air sideways with the aircraft through JSBSim's east
        gust input, so it never sideslips: the longitudinal model's own assumption, as it has
        no lateral aerodynamics to hold its heading. Without it JSBSim's Dryden and Tustin
        turbulence, whose side component the longitudinal aircraft cannot answer, sideslips
        it, the wind-axis drag then pushes sideways ahead of the centre of mass and it yaws
        out of its plane within seconds (docs/AUTOPILOT.md). The turbulence's longitudinal
        components are JSBSim's unchanged. Steady wind and gusts are in the vertical plane
        already, so calm and steady-wind flights are the same either way."""
        _silence()
        self.six_dof = bool(six_dof)
        self.planar = (not self.six_dof) if planar is None else bool(planar)
        self._quat = (0.0, 0.0, 0.0, 1.0)
        self.root = Path(root) if root is not None else jsbsim_root()
        if not (self.root / "aircraft" / aircraft / f"{aircraft}.xml").is_file():
            raise SimulationError(f"no aircraft {aircraft!r} under {self.root}/aircraft; "
                                  "run `jsbsim-mxs generate`")
        self.frames_per_step = int(frames_per_step)
        self.dt = physics.CONTROL_DT
        self.aircraft = aircraft
        self.integrators = dict(integrators or physics.INTEGRATORS)
        self.h0_ft = physics.START_ALTITUDE_M / FT
        self._nominal_mass = (0.0, 0.0)
        self.reload()
        self.reset(Start(15.0, 0.0, 0.0))
        # The nominal mass and pitch inertia, as JSBSim computes them (valid after a run_ic).
        mass, _, iyy = self.mass_properties()
        self._nominal_mass = (mass, iyy)

    def reload(self) -> None:
        """Load the aircraft into a fresh JSBSim instance (tens of ms: it parses the file).

        JSBSim carries last-ulp traces of earlier starts through its initial-condition object,
        so bit-for-bit reproduction of a trajectory needs a fresh instance; the environment
        reloads on every seeded reset.
        """
        aircraft = self.aircraft
        fdm = jsbsim.FGFDMExec(str(self.root))
        fdm.set_debug_level(0)
        # dt must be set before the model loads (filters read it at load time).
        fdm.set_dt(self.dt / self.frames_per_step)
        folder = f"aircraft/{aircraft}"
        build = aircraft + LONGITUDINAL_BUILD
        # Without six_dof the lateral functions are off, and the longitudinal build flies the
        # same bit for bit without evaluating them (1.4-1.5x the frames/s: tools/bench_builds.py).
        if not self.six_dof and (self.root / folder / f"{build}.xml").is_file():
            loaded = fdm.load_model_with_paths(build, folder, f"{folder}/Engines",
                                               f"{folder}/Systems", False)
        else:
            loaded = fdm.load_model(aircraft)
        if not loaded:
            raise SimulationError(f"JSBSim could not load {aircraft!r} from {self.root}")
        self.fdm = fdm
        pm = fdm.get_property_manager()
        self._node = {k: pm.get_node(v, False) for k, v in _READ.items()}
        # Bound getters, looked up once: the per-step reads are the wrapper's main cost.
        self._get = {k: n.get_double_value for k, n in self._node.items() if n is not None}
        self._elevator = pm.get_node(ELEVATOR, False)
        self._throttle = pm.get_node(THROTTLE, False)
        if any(n is None for n in (*self._node.values(), self._elevator, self._throttle)):
            raise SimulationError("aircraft is missing a property the wrapper needs")
        self._aileron = pm.get_node(AILERON, False)
        self._rudder = pm.get_node(RUDDER, False)
        self._lateral_on = pm.get_node(LATERAL_ON, False)
        self.has_lateral = all(n is not None for n in (self._aileron, self._rudder,
                                                       self._lateral_on))
        if self.six_dof and not self.has_lateral:
            raise SimulationError(f"aircraft {aircraft!r} has no aileron and rudder: it is the "
                                  "longitudinal-only build")
        self._scales = {k: pm.get_node(prop, False) for k, (prop, _) in SCALE_PROPERTIES.items()}
        self._point_masses = [
            (pm.get_node(f"inertia/pointmass-weight-lbs{f'[{i}]' if i else ''}", False),
             pm.get_node(f"inertia/pointmass-location-X-inches{f'[{i}]' if i else ''}", False))
            for i in range(3)]
        self.has_airframe = all(n is not None for n in self._scales.values()) and all(
            n is not None for pair in self._point_masses for n in pair)
        if not hasattr(self, "airframe"):
            self.airframe: Airframe = NOMINAL
        self._pitch = 0.0  # unwrapped pitch, rad
        self._last_pitch = 0.0
        self._h_start_ft = self.h0_ft
        self.wind: Wind = CALM
        self._gust_at: float | None = None  # sim time at which the cosine gust is triggered
        self._gust_until = 0.0  # sim time by which JSBSim's cosine gust has run its course

    # --- episode control ---------------------------------------------------------------------
    def reset(self, start: Start, wind: Wind = CALM, turbulence_seed: int = 0) -> list[float]:
        """Put the aircraft at `start` in `wind`, position zero, and return the 13-state.

        `start.u` and `start.w` are air-relative. With turbulence the start altitude is the
        turbulence height (JSBSim scales MIL-spec turbulence by altitude above sea level, and
        our ground is at sea level); otherwise it is `physics.START_ALTITUDE_M`.
        `turbulence_seed` seeds JSBSim's turbulence stream (atmosphere/randomseed).
        """
        fdm = self.fdm
        # No turbulence through the initial condition: JSBSim's Tustin filter divides by the
        # frame time, which is zero in run_ic (NaN for ever after).
        fdm[_TURB[2]] = 0
        if self._gust_until > self.time:
            self._finish_cosine_gust()
        self.wind = wind
        turb = wind.turbulence
        self.h0_ft = (turb.height if turb else physics.START_ALTITUDE_M) / FT
        theta = wrap(start.theta)
        self._check_start(start, theta, wind)
        self._set_initial_conditions(start, theta, wind)
        fdm.reset_to_initial_conditions(0)
        # After the reset, which zeroes FGWinds' inputs; zero wind leaves every bit as it was.
        fdm[_WIND_IN[0]] = wind.north / FT
        fdm[_WIND_IN[1]] = wind.down / FT
        # The reset puts declared properties back to their defaults and restores JSBSim's
        # default integrators, so controls and integrators go on after it.
        self.set_controls(start.elevator, start.throttle)
        if self.has_lateral:
            self._lateral_on.set_double_value(1.0 if self.six_dof else 0.0)
            self.set_lateral_controls(start.aileron, start.rudder)
        elif start.aileron != 0.0 or start.rudder != 0.0:
            raise SimulationError("lateral controls need Simulator(six_dof=True)")
        for name, value in self.integrators.items():
            fdm[name] = value
        self._apply_airframe()
        # run_ic() seeds the integrators' history from the accelerations of the frame before it,
        # so it runs twice: the second seeds it with this start's own accelerations.
        fdm.run_ic()
        fdm.run_ic()
        self._set_turbulence(turb, turbulence_seed)
        self._arm_gust(wind.gust)
        # Height is measured from where JSBSim put the start, so z starts at exactly zero.
        self._h_start_ft = self._node["h"].get_double_value()
        self._last_pitch = theta
        self._pitch = self._continuous_pitch()
        self._quat = (0.0, 0.0, 0.0, 1.0)
        return self.state()

    def _check_start(self, start: Start, theta: float, wind: Wind) -> None:
        """A lateral start needs the 6-DoF aircraft; a banked one, a pitch JSBSim holds as
        such and still air."""
        if start.lateral:
            if not self.six_dof:
                raise ValueError("a start with sideslip, roll or yaw rate, bank or lateral "
                                 "controls needs Simulator(six_dof=True)")
            if start.phi != 0.0 and (abs(theta) > math.pi / 2 or not wind.calm):
                raise ValueError("a banked start must have |pitch| <= 90 deg and no wind")

    def _set_initial_conditions(self, start: Start, theta: float, wind: Wind) -> None:
        """JSBSim's initial condition of `start` (pitch `theta`) in `wind`, at height h0_ft."""
        fdm = self.fdm
        # Ground-relative body velocity = air-relative + the wind in body axes (vertical plane).
        c, s_ = math.cos(theta), math.sin(theta)
        wu = wind.north * c - wind.down * s_
        ww = wind.north * s_ + wind.down * c
        # JSBSim stores pitch beyond +-90 deg as 180 - |theta| with roll and yaw of 180 deg.
        flipped = abs(theta) > math.pi / 2
        euler_theta = math.copysign(math.pi, theta) - theta if flipped else theta
        flip = 180.0 if flipped else 0.0
        # Velocities go to zero before the angles change, so JSBSim's IC does not re-rotate the
        # previous start's velocity. (Its wind bookkeeping still keeps last-ulp traces of earlier
        # starts; `reload()` gives a clean slate for bit-exact reproduction.)
        for name, value in (
            ("ic/u-fps", 0.0), ("ic/v-fps", 0.0), ("ic/w-fps", 0.0),
            # Level first: at the previous start's +-90 deg pitch, roll and yaw are undefined,
            # and JSBSim rebuilds the attitude from Euler angles at each angle set.
            ("ic/theta-rad", 0.0), ("ic/phi-deg", 0.0), ("ic/psi-true-deg", 0.0),
            ("ic/lat-gc-deg", 0.0), ("ic/long-gc-deg", 0.0), ("ic/h-sl-ft", self.h0_ft),
            ("ic/phi-deg", flip + math.degrees(start.phi)), ("ic/psi-true-deg", flip),
            ("ic/theta-rad", euler_theta),
            ("ic/u-fps", (start.u + wu) / FT), ("ic/v-fps", start.v / FT),
            ("ic/w-fps", (start.w + ww) / FT),
            ("ic/p-rad_sec", start.p), ("ic/q-rad_sec", start.q), ("ic/r-rad_sec", start.r),
        ):
            fdm[name] = value

    def _arm_gust(self, g: Gust | None) -> None:
        """Load a 1-cosine gust into JSBSim; `step` starts it at its start time."""
        self._gust_at = None
        self._gust_until = 0.0
        if g is not None:
            for name, value in (("startup-duration-sec", g.rise), ("steady-duration-sec", g.hold),
                                ("end-duration-sec", g.fall), ("frame", _GUST_FRAME_NED),
                                ("magnitude-ft_sec", math.hypot(g.north, g.down) / FT),
                                ("X-velocity-ft_sec", g.north), ("Y-velocity-ft_sec", 0.0),
                                ("Z-velocity-ft_sec", g.down)):
                self.fdm[_COSINE + name] = value
            self._gust_at = g.start

    def set_airframe(self, airframe: Airframe) -> None:
        """Fly this airframe from the next `reset` on (jsbsim_mxs.aero.airframe)."""
        if not airframe.nominal and not self.has_airframe:
            raise SimulationError("this aircraft file has no uncertainty properties: run "
                                  "`jsbsim-mxs generate`")
        self.airframe = airframe

    def _apply_airframe(self) -> None:
        # After reset_to_initial_conditions, which puts the declared scale properties back to 1,
        # and before run_ic, which computes the mass properties the start accelerations use.
        if not self.has_airframe:
            return
        a = self.airframe
        if a.nominal and not any(w.get_double_value() for w, _ in self._point_masses):
            for node in self._scales.values():
                node.set_double_value(1.0)  # exactly as the aircraft file declares
            return
        for name, node in self._scales.items():
            node.set_double_value(getattr(a, name))
        weights = a.point_masses(*self._nominal_mass)
        xs = (0.0, POINT_MASS_ARM_M, -POINT_MASS_ARM_M)
        for (w_node, x_node), w, x in zip(self._point_masses, weights, xs, strict=True):
            w_node.set_double_value(w * _KG_TO_LBS)
            x_node.set_double_value(x * _M_TO_IN if w else 0.0)

    def mass_properties(self) -> tuple[float, float, float]:
        """JSBSim's current mass (kg), CG x aft of the nominal one (m) and Iyy (kg m2)."""
        fdm = self.fdm
        return (fdm[_MASS[0]] * SLUG_KG, fdm["inertia/cg-x-in"] * 0.0254,
                fdm[_MASS[1]] * SLUG_KG * FT**2)

    def set_actuator(self, on: bool) -> None:
        """Route the elevator through the aircraft's servo model (lag and rate limit) or not."""
        self.fdm[ACTUATOR] = 1.0 if on else 0.0

    def set_controls(self, elevator: float, throttle: float) -> None:
        """Elevator in rad (positive trailing edge up, nose-up), throttle 0..1.

        JSBSim integrates at the start of each frame with the accelerations of the previous one,
        so new controls act from the second frame of the next step (see README, "Physics").
        """
        self._elevator.set_double_value(elevator)
        self._throttle.set_double_value(throttle)

    def set_lateral_controls(self, aileron: float, rudder: float) -> None:
        """Aileron (positive rolls right wing down) and rudder (positive: nose left), rad."""
        if not self.has_lateral:
            raise SimulationError("the longitudinal-only aircraft has no aileron or rudder")
        if not self.six_dof and (aileron != 0.0 or rudder != 0.0):
            raise SimulationError("lateral controls need Simulator(six_dof=True)")
        self._aileron.set_double_value(aileron)
        self._rudder.set_double_value(rudder)

    def step(self) -> list[float]:
        """Advance one control step with the controls held; return the 13-state."""
        run = self.fdm.run
        if self.planar and self.wind.turbulence is not None:
            fdm, g = self.fdm, self._get
            for _ in range(self.frames_per_step):
                if self._gust_at is not None:
                    self._maybe_start_gust()
                # The air moves sideways with the aircraft (as last frame): no sideslip, so
                # no side force and nothing to yaw it. An east gust g adds g times the body y
                # axis's east component (Tl2b[1][1]: 1 in the plane, -1 heading back after a
                # half roll) to the body's side velocity through the air.
                phi, theta, psi = g["phi"](), g["theta"](), g["psi"]()
                east = (math.cos(phi) * math.cos(psi)
                        + math.sin(phi) * math.sin(theta) * math.sin(psi))
                if abs(east) > 0.5:
                    fdm[_EAST_GUST] += fdm[_SIDE_AIR] / east
                run()
        elif self._gust_at is None:
            for _ in range(self.frames_per_step):
                run()
        else:
            for _ in range(self.frames_per_step):
                if self._gust_at is not None:
                    self._maybe_start_gust()
                run()
        self._pitch = self._continuous_pitch()
        return self.state()

    # --- wind --------------------------------------------------------------------------------
    def _set_turbulence(self, turb, seed: int) -> None:
        fdm = self.fdm
        if turb is None:
            # JSBSim's defaults: MIL-spec type with severity 0, which disables it.
            fdm[_TURB[0]], fdm[_TURB[1]], fdm[_TURB[2]] = TURB_TYPE["dryden"], 0.0, 0
            return
        w20, index = SEVERITIES[turb.severity]
        fdm["atmosphere/randomseed"] = int(seed)
        fdm[_TURB[0]], fdm[_TURB[1]], fdm[_TURB[2]] = TURB_TYPE[turb.model], w20 / FT, index

    def _maybe_start_gust(self) -> None:
        # Triggered before the first frame at or after the gust's start time, so JSBSim's
        # profile runs from there (to within one 2.5 ms frame).
        t = self.fdm.get_sim_time()
        if t >= self._gust_at - 1e-9:
            g = self.wind.gust
            self.fdm[_COSINE + "start"] = 1
            self._gust_at = None
            self._gust_until = t + g.rise + g.hold + g.fall + 2 * self.fdm.get_delta_t()

    def _finish_cosine_gust(self) -> None:
        # JSBSim keeps a running gust's direction until the gust ends, and a reset does not
        # clear it; one frame with (near) zero durations ends it, so the next gust starts clean.
        fdm = self.fdm
        for name in ("startup-duration-sec", "steady-duration-sec", "end-duration-sec"):
            fdm[_COSINE + name] = 1e-9
        fdm[_COSINE + "start"] = 1
        fdm.run()
        self._gust_until = 0.0

    def wind_now(self) -> tuple[float, float]:
        """Total wind (north, down) in m/s at the aircraft, as JSBSim computed it last frame."""
        g = self._get
        return g["wind_n"]() * FT, g["wind_d"]() * FT

    def air_velocity(self, s: list[float]) -> tuple[float, float]:
        """Air-relative body velocities (u, w) in m/s for the state `s` from `state()`."""
        n, d = self.wind_now()
        if n == 0.0 and d == 0.0:
            return s[3], s[5]
        c, sn = math.cos(self._pitch), math.sin(self._pitch)
        return s[3] - (n * c - d * sn), s[5] - (n * sn + d * c)

    # --- reading -----------------------------------------------------------------------------
    def _continuous_pitch(self) -> float:
        g = self._get
        theta = g["theta"]()
        psi = g["psi"]()
        # atan2(sin, cos * cos psi) undoes JSBSim's 180 deg roll/yaw flip past the vertical.
        wrapped = math.atan2(math.sin(theta), math.cos(theta) * math.cos(psi))
        unwrapped = self._last_pitch + wrap(wrapped - wrap(self._last_pitch))
        self._last_pitch = unwrapped
        return unwrapped

    @property
    def pitch(self) -> float:
        """Continuous pitch in (-pi, pi]."""
        return wrap(self._pitch)

    @property
    def pitch_unwrapped(self) -> float:
        return self._pitch

    def _attitude_quaternion(self) -> tuple[float, float, float, float]:
        """World-to-body (qi, qj, qk, qw) from JSBSim's Euler angles, in the hemisphere of the
        previous one, so it stays continuous as an integrated quaternion would."""
        g = self._get
        hr, ht, hp = 0.5 * g["phi"](), 0.5 * g["theta"](), 0.5 * g["psi"]()
        cr, sr, ct, st, cp, sp = (math.cos(hr), math.sin(hr), math.cos(ht), math.sin(ht),
                                  math.cos(hp), math.sin(hp))
        q = (sr * ct * cp - cr * st * sp, cr * st * cp + sr * ct * sp,
             cr * ct * sp - sr * st * cp, cr * ct * cp + sr * st * sp)
        if sum(a * b for a, b in zip(q, self._quat, strict=True)) < 0.0:
            q = (-q[0], -q[1], -q[2], -q[3])
        self._quat = q
        return q

    def state(self) -> list[float]:
        """The 13-state as a list of floats (cheaper than an array at this size)."""
        g = self._get
        if self.six_dof:
            qi, qj, qk, qw = self._attitude_quaternion()
            return [
                g["x"]() * FT, g["y"]() * FT, (self._h_start_ft - g["h"]()) * FT,
                g["u"]() * FT, g["v"]() * FT, g["w"]() * FT, qi, qj, qk, qw,
                g["p"](), g["q"](), g["r"](),
            ]
        half = 0.5 * self._pitch
        return [
            g["x"]() * FT, g["y"]() * FT, (self._h_start_ft - g["h"]()) * FT,
            g["u"]() * FT, g["v"]() * FT, g["w"]() * FT,
            0.0, math.sin(half), 0.0, math.cos(half),
            g["p"](), g["q"](), g["r"](),
        ]

    @property
    def alpha(self) -> float:
        return self._get["alpha"]()

    @property
    def beta(self) -> float:
        return self._get["beta"]()

    @property
    def bank(self) -> float:
        """Euler roll angle phi (rad), as JSBSim reports it."""
        return self._get["phi"]()

    def air_velocity3(self) -> tuple[float, float, float]:
        """Air-relative body velocity (u, v, w) in m/s, as JSBSim's aerodynamics see it."""
        g = self._get
        return g["u_air"]() * FT, g["v_air"]() * FT, g["w_air"]() * FT

    @property
    def airspeed(self) -> float:
        return self._get["vt"]() * FT

    @property
    def time(self) -> float:
        return self.fdm.get_sim_time()

    def accelerations(self) -> tuple[float, float, float]:
        """Body accelerations u-dot, w-dot (m/s2) and q-dot (rad/s2) at the current state."""
        f = self.fdm
        return (f["accelerations/udot-ft_sec2"] * FT, f["accelerations/wdot-ft_sec2"] * FT,
                f["accelerations/qdot-rad_sec2"])

    def forces(self) -> tuple[float, float, float]:
        """Total body forces X, Z (N) and pitching moment about the CG (N m), gravity excluded."""
        f = self.fdm
        return (f["forces/fbx-total-lbs"] * LBF, f["forces/fbz-total-lbs"] * LBF,
                f["moments/m-total-lbsft"] * LBF * FT)


def is_finite(state: list[float] | np.ndarray) -> bool:
    return bool(np.isfinite(state).all())
