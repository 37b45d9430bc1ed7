"""Does the MXS2 model spin? Pro-spin inputs from a stall entry, flown in JSBSim (issue 27).

The entry: the published 15 m/s start, power off (throttle 0; the thrust fit then drags a
little, as a windmilling propeller does), full up-elevator from the first step; when alpha first
passes the wing's stall (or after `rudder_by_s`), full rudder in the spin's direction (the
model's rudder is positive nose-left, so a right spin takes negative rudder) and the aileron
held at its setting (+1 full, with the spin; -1 against). Flown for `duration_s` in the 6-DoF
aircraft, its rate terms scaled as `scales` says (aero/mxs/scale/*).

The developed spin is measured over the last `window_s`: the rotation about the vertical
(Omega_down = -p sin(theta) + q sin(phi) cos(theta) + r cos(phi) cos(theta), turns per second),
the descent rate and height per turn, alpha, sideslip and the body rate's magnitude. A flight
spins when over that window it turns at least 0.2 turn/s one way all the time, beyond the stall
(alpha above 15 deg throughout), and descends; steep below 45 deg of mean alpha, moderate to
65 deg, flat above.

`spin_starts` draws MXS6-v0 start states from the developed spin (for the spin_recovery
manoeuvre, jsbsim_mxs.envs.rewards_lateral) and `standard_recovery` is the open-loop standard
recovery as env actions (tools/spin_recovery_baseline.py flies it).
"""

from __future__ import annotations

import functools
import math
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import paths
from ..aero import xml
from ..aero.fits import load_fits
from ..aero.xml import FIN_RATES_SCALE, WING_RATES_SCALE
from .sim import Simulator, Start

FULL_ELEVATOR = math.radians(30.0)
FULL_RUDDER = math.radians(30.0)
FULL_AILERON = math.radians(30.0)
#: The tunnel's range (docs/LATERAL.md): beyond it the model is extrapolated.
TUNNEL_ALPHA_DEG = (-16.3, 13.9)
TUNNEL_BETA_DEG = 30.0


@dataclass(frozen=True)
class SpinInputs:
    direction: int = 1            # +1: a right spin (nose right), -1: left
    aileron: float = 0.0          # fraction of full aileron, positive rolling with the spin
    elevator: float = 1.0         # fraction of full up-elevator
    duration_s: float = 20.0
    window_s: float = 6.0
    rudder_by_s: float = 2.0      # full rudder at the stall, or by then
    wing_rates: float = 1.0       # the rate terms' scales (jsbsim_mxs.aero.lateral.RateScales)
    fin_rates: float = 1.0


@dataclass(frozen=True)
class SpinResult:
    spins: bool
    kind: str                     # "steep", "moderate", "flat" or "none"
    alpha_deg: float              # means over the window
    alpha_std_deg: float          # alpha's oscillation over the window (standard deviation)
    beta_deg: float
    rate_dps: float               # |body rate|
    turns_per_s: float            # about the vertical, positive in the spin's direction
    descent_mps: float
    height_per_turn_m: float
    airspeed_mps: float
    pitch_deg: float
    bank_deg: float
    alpha_range_deg: tuple[float, float]   # over the whole flight after the rudder
    beta_max_deg: float
    outside_tunnel: float         # fraction of the window beyond the tunnel's alpha or beta
    trace: np.ndarray             # t, alpha, beta, omega_down, z, V, p, q, r (every step)


def fly_spin(sim: Simulator, inputs: SpinInputs, stall_deg: float) -> SpinResult:
    """Fly the entry and the spin in `sim` (Simulator(six_dof=True)); measure it."""
    start = Start(15.0 * math.cos(math.radians(2.0575)), 15.0 * math.sin(math.radians(2.0575)),
                  math.radians(2.0575), elevator=inputs.elevator * FULL_ELEVATOR, throttle=0.0)
    sim.reset(start)
    sim.fdm[WING_RATES_SCALE] = inputs.wing_rates
    sim.fdm[FIN_RATES_SCALE] = inputs.fin_rates
    d = float(np.sign(inputs.direction))
    steps = round(inputs.duration_s / sim.dt)
    rows, t_rudder = [], None
    for i in range(steps):
        t = i * sim.dt
        if t_rudder is None and (math.degrees(sim.alpha) >= stall_deg or t >= inputs.rudder_by_s):
            t_rudder = t
            sim.set_lateral_controls(d * inputs.aileron * FULL_AILERON, -d * FULL_RUDDER)
        s = sim.step()
        f = sim.fdm
        phi, theta = f["attitude/phi-rad"], f["attitude/theta-rad"]
        p, q, r = s[10], s[11], s[12]
        omega_down = (-p * math.sin(theta) + q * math.sin(phi) * math.cos(theta)
                      + r * math.cos(phi) * math.cos(theta))
        rows.append((t + sim.dt, sim.alpha, sim.beta, omega_down, s[2], sim.airspeed, p, q, r,
                     theta, phi))
        if not all(math.isfinite(x) for x in s):
            break
    return _measure(np.array(rows), inputs, d, t_rudder or 0.0)


def _measure(tr: np.ndarray, inputs: SpinInputs, d: float, t_rudder: float) -> SpinResult:
    t = tr[:, 0]
    win = t > t[-1] - inputs.window_s
    after = t > t_rudder
    a, b = np.degrees(tr[:, 1]), np.degrees(tr[:, 2])
    turns = d * tr[win, 3] / (2 * math.pi)
    dt = float(t[win][-1] - t[win][0])
    descent = float(tr[win, 4][-1] - tr[win, 4][0]) / dt
    tps = float(np.mean(turns))
    spins = bool(np.all(turns > 0.2) and np.all(a[win] > 15.0) and descent > 0)
    mean_a = float(np.mean(a[win]))
    kind = "none" if not spins else "steep" if mean_a < 45 else "moderate" if mean_a < 65 \
        else "flat"
    outside = ((a[win] < TUNNEL_ALPHA_DEG[0]) | (a[win] > TUNNEL_ALPHA_DEG[1])
               | (np.abs(b[win]) > TUNNEL_BETA_DEG))
    rate = np.degrees(np.linalg.norm(tr[win, 6:9], axis=1))
    return SpinResult(
        spins, kind, mean_a, float(np.std(a[win])), float(np.mean(d * b[win])),
        float(np.mean(rate)), tps, descent,
        descent / tps if tps > 0 else math.inf, float(np.mean(tr[win, 5])),
        float(np.degrees(np.mean(tr[win, 9]))), float(np.degrees(np.mean(d * tr[win, 10]))),
        (float(a[after].min()), float(a[after].max())), float(np.abs(b[after]).max()),
        float(np.mean(outside)), tr)


# --- the uncertain airframes -------------------------------------------------------------------
def split_fits_text(text: str, fin_factor: float) -> str:
    """The fits file with the fin's side force scaled by `fin_factor` and the wing-body's
    slender-body terms moved to keep the total sideslip derivatives at alpha = 0 (the data fix
    the sum well, the split less: docs/LATERAL.md). The fin's yaw and roll damping scale too."""
    values = {k: float(v) for k, v in re.findall(r"(?m)^(\w+) = ([-+0-9.e]+)", text)}
    a, h, l_, b = (values[k] for k in ("fin_slope", "fin_height_m", "fin_arm_m", "span_m"))
    da = (fin_factor - 1.0) * a
    new = {"fin_slope": a * fin_factor, "fin_flat_plate": values["fin_flat_plate"] * fin_factor,
           "cy_slender": values["cy_slender"] + da,
           "cl_slender": values["cl_slender"] + da * h / b,
           "cn_slender": values["cn_slender"] - da * l_ / b}
    for key, v in new.items():
        text, n = re.subn(rf"(?m)^{key} = [-+0-9.e]+", f"{key} = {v!r}", text)
        assert n == 1, key
    return text


def variant_root(root: Path, *, fin_factor: float = 1.0, ixz_kgm2: float = 0.0) -> Path:
    """A JSBSim root under `root` holding the aircraft with a fin/wing-body split or an Ixz."""
    craft = paths.aircraft_dir()
    target = root / "aircraft" / craft.name
    root.mkdir(parents=True, exist_ok=True)
    if fin_factor != 1.0:  # a different aircraft: generate it
        fits_path = root / "mxs2_fits.toml"
        fits_path.write_text(split_fits_text((craft / "mxs2_fits.toml").read_text(), fin_factor))
        for path, content in xml.generated_files(load_fits(fits_path), root).items():
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(content)
    else:
        shutil.copytree(craft, target, dirs_exist_ok=True)
    if ixz_kgm2:
        craft_xml = target / f"{craft.name}.xml"
        text = craft_xml.read_text()
        at = text.index("</izz>") + len("</izz>")
        craft_xml.write_text(text[:at] + f'\n    <ixz unit="KG*M2">{ixz_kgm2!r}</ixz>' + text[at:])
    return root


# --- starts in the developed spin, and the standard recovery ---------------------------------
#: The developed spin the recovery starts from: the moderate one (docs/LATERAL.md).
SPIN_ENTRY = SpinInputs(elevator=0.2, aileron=1.0)


@functools.cache
def developed_spin(entry: SpinInputs = SPIN_ENTRY) -> SpinResult:
    """The entry flown once per process, in a Simulator of its own (about 1 s of CPU)."""
    sim = Simulator(six_dof=True)
    return fly_spin(sim, entry, math.degrees(load_fits().wing_lift.alpha_pos_stall_rad))


def spin_state(spin: SpinResult, rng: np.random.Generator,
               entry: SpinInputs = SPIN_ENTRY) -> dict[str, float]:
    """An MXS6-v0 `options["state"]` at a random moment of the spin's last `window_s` and a
    random direction (the left spin is the right one mirrored); surfaces as the spin holds
    them, power off."""
    tr = spin.trace
    late = np.flatnonzero(tr[:, 0] > tr[-1, 0] - entry.window_s)
    i, d = int(rng.choice(late)), float(rng.choice((-1.0, 1.0)))
    _, a, b, _, _, v_, p, q, rr, theta, phi = tr[i]
    return {"u": v_ * math.cos(a) * math.cos(b), "v": d * v_ * math.sin(b),
            "w": v_ * math.sin(a) * math.cos(b), "theta": theta, "phi": d * phi,
            "p": d * p, "q": q, "r": d * rr, "throttle": 0.0,
            "elevator": entry.elevator * FULL_ELEVATOR,
            "aileron": d * entry.aileron * FULL_AILERON, "rudder": -d * FULL_RUDDER}


def spin_starts(n: int, seed: int, entry: SpinInputs = SPIN_ENTRY) -> list[dict[str, float]]:
    """`n` states of the developed spin (`spin_state`), drawn with `seed`."""
    rng = np.random.default_rng(seed)
    spin = developed_spin(entry)
    return [spin_state(spin, rng, entry) for _ in range(n)]


# The 15 m/s level trim (elevator deg, throttle) a recovery ends in, and MXS6-v0's bound on its
# elevator-rate action (rad/s), which recoveries drive the elevator at.
LEVEL_TRIM = (-4.388, 0.2433)
RATE_LIMIT = math.radians(60.0)


def rate_towards(target: float, elevator: float) -> float:
    """The elevator-rate action (rad/s) that moves the elevator from `elevator` to `target`
    (rad) within one 0.01 s control period, at most at the rate limit."""
    return min(max((target - elevator) / 0.01, -RATE_LIMIT), RATE_LIMIT)


def standard_recovery(t: float, direction: float, elevator: float,
                      opposite_s: float = 0.3, forward_deg: float = -5.0,
                      pull_deg: float = 3.0, pull_s: float = 1.25,
                      trim: tuple[float, float] = LEVEL_TRIM) -> np.ndarray:
    """The open-loop standard recovery as an MXS6-v0 action at time `t` (s) of a spin turning
    `direction` (+1 right): power off, ailerons neutral, full opposite rudder and the elevator
    forward to `forward_deg` for `opposite_s`; then rudder centred and the elevator at
    `pull_deg` for `pull_s` to pull out of the dive; then the 15 m/s trim (`trim`: elevator
    deg, throttle). The elevator is driven at the env's rate limit towards each target from
    `elevator` (rad), the position now. Timings: the best of 135 on seed 0's starts
    (docs/LATERAL.md, "The standard recovery's timing")."""
    if t < opposite_s:
        target, throttle, rudder = forward_deg, 0.0, direction * FULL_RUDDER
    elif t < opposite_s + pull_s:
        target, throttle, rudder = pull_deg, 0.0, 0.0
    else:
        target, throttle, rudder = trim[0], trim[1], 0.0
    return np.array([rate_towards(math.radians(target), elevator), throttle, 0.0, rudder],
                    np.float32)
