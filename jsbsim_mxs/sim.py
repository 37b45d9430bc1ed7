"""The one place that talks to JSBSim: load the MXS2 once, reset, set controls, step, read state.

`Simulator.step` advances one 0.01 s control step (several JSBSim frames) with the controls
held. The state is MODEL.md's 13-vector in SI units: world north-east-down position from the start,
body velocities, the world-to-body quaternion (qi, qj, qk, qw) and body rates. JSBSim's Euler
pitch stops at +-90 deg, so the wrapper follows a continuous (unwrapped) pitch through loops and
builds the quaternion from it, which keeps the quaternion continuous as an integrated one would be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import jsbsim
import numpy as np

from . import physics
from .paths import AIRCRAFT, jsbsim_root

FT = 0.3048
LBF = 4.4482216152605
STATE_NAMES = ("x", "y", "z", "u", "v", "w", "qx", "qy", "qz", "qw", "p", "q", "r")
ELEVATOR = "fcs/mxs/elevator-rad"
THROTTLE = "fcs/mxs/throttle-norm"

_READ = {
    "x": "position/from-start-neu-n-ft", "y": "position/from-start-neu-e-ft",
    "h": "position/h-sl-ft", "u": "velocities/u-fps", "v": "velocities/v-fps",
    "w": "velocities/w-fps", "p": "velocities/p-rad_sec", "q": "velocities/q-rad_sec",
    "r": "velocities/r-rad_sec", "theta": "attitude/theta-rad", "psi": "attitude/psi-rad",
    "alpha": "aero/alpha-rad", "vt": "velocities/vt-fps",
}


class SimulationError(RuntimeError):
    """JSBSim could not load or initialise the aircraft."""


@dataclass(frozen=True)
class Start:
    """A longitudinal start state (SI, radians). Position is relative to the start."""

    u: float
    w: float
    theta: float
    q: float = 0.0
    elevator: float = 0.0
    throttle: float = 0.0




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
                 integrators: dict[str, int] | None = None) -> None:
        _silence()
        self.root = Path(root) if root is not None else jsbsim_root()
        if not (self.root / "aircraft" / aircraft / f"{aircraft}.xml").is_file():
            raise SimulationError(f"no aircraft {aircraft!r} under {self.root}/aircraft; "
                                  "run `jsbsim-mxs generate`")
        self.frames_per_step = int(frames_per_step)
        self.dt = physics.CONTROL_DT
        self.aircraft = aircraft
        self.integrators = dict(integrators or physics.INTEGRATORS)
        self.h0_ft = physics.START_ALTITUDE_M / FT
        self.reload()
        self.reset(Start(15.0, 0.0, 0.0))

    def reload(self) -> None:
        """Load the aircraft into a fresh JSBSim instance (a few ms).

        JSBSim carries last-ulp traces of earlier starts through its initial-condition object,
        so bit-for-bit reproduction of a trajectory needs a fresh instance; the environment
        reloads on every seeded reset.
        """
        aircraft = self.aircraft
        fdm = jsbsim.FGFDMExec(str(self.root))
        fdm.set_debug_level(0)
        # dt must be set before the model loads (filters read it at load time).
        fdm.set_dt(self.dt / self.frames_per_step)
        if not fdm.load_model(aircraft):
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
        self._pitch = 0.0  # unwrapped pitch, rad
        self._last_pitch = 0.0
        self._h_start_ft = self.h0_ft

    # --- episode control ---------------------------------------------------------------------
    def reset(self, start: Start) -> list[float]:
        """Put the aircraft at `start`, position zero, and return the 13-state."""
        fdm = self.fdm
        theta = wrap(start.theta)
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
            ("ic/phi-deg", flip), ("ic/psi-true-deg", flip), ("ic/theta-rad", euler_theta),
            ("ic/u-fps", start.u / FT), ("ic/v-fps", 0.0), ("ic/w-fps", start.w / FT),
            ("ic/p-rad_sec", 0.0), ("ic/q-rad_sec", start.q), ("ic/r-rad_sec", 0.0),
        ):
            fdm[name] = value
        fdm.reset_to_initial_conditions(0)
        # The reset puts declared properties back to their defaults and restores JSBSim's
        # default integrators, so controls and integrators go on after it.
        self.set_controls(start.elevator, start.throttle)
        for name, value in self.integrators.items():
            fdm[name] = value
        # run_ic() seeds the integrators' history from the accelerations of the frame before it,
        # so it runs twice: the second seeds it with this start's own accelerations.
        fdm.run_ic()
        fdm.run_ic()
        # Height is measured from where JSBSim put the start, so z starts at exactly zero.
        self._h_start_ft = self._node["h"].get_double_value()
        self._last_pitch = theta
        self._pitch = self._continuous_pitch()
        return self.state()

    def set_controls(self, elevator: float, throttle: float) -> None:
        """Elevator in rad (positive trailing edge up, nose-up), throttle 0..1.

        JSBSim integrates at the start of each frame with the accelerations of the previous one,
        so new controls act from the second frame of the next step (see README, "Physics").
        """
        self._elevator.set_double_value(elevator)
        self._throttle.set_double_value(throttle)

    def step(self) -> list[float]:
        """Advance one control step with the controls held; return the 13-state."""
        run = self.fdm.run
        for _ in range(self.frames_per_step):
            run()
        self._pitch = self._continuous_pitch()
        return self.state()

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

    def state(self) -> list[float]:
        """The 13-state as a list of floats (cheaper than an array at this size)."""
        g = self._get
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
