"""Figures of a 6-DoF flight: ground track, side view (the attitude shown by the wing), traces.

The flight is a mapping of equal-length arrays: `time`, `x`, `y`, `z` (m, north-east-down from
the start), `phi`, `theta`, `psi` (Euler angles, rad), `p`, `r`, `beta` (rad/s, rad), `aileron`,
`rudder`, `elevator` (rad). Every 0.25 s the wing is drawn as a line through the aircraft,
rotated by the attitude: in the ground track it shortens as the aircraft banks, in the side
view (looking from the side, +y into the page) it grows as it does, so a roll shows as a
sequence of wing lines turning over. Agg canvas, no pyplot, like `jsbsim_mxs.plots.plots`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

REQUIRED = ("time", "x", "y", "z", "phi", "theta", "psi", "p", "r", "beta", "aileron",
            "rudder", "elevator")
SPAN = 1.1  # m; the wing lines are drawn at 2x scale to be visible


def _wing_tips(phi: float, theta: float, psi: float) -> np.ndarray:
    """World (N, E, D) offsets of the right wing tip (body y = +span) for an attitude."""
    cr, sr, ct, st, cp, sp = (math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta),
                              math.cos(psi), math.sin(psi))
    # Column 2 of the body-to-world matrix (ZYX Euler): the body y axis in world axes.
    return np.array([sr * st * cp - cr * sp, sr * st * sp + cr * cp, sr * ct]) * SPAN


def plot_flight_3d(flight: Mapping[str, Any], path: str | Path, title: str = "") -> Path:
    # heavy
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    for name in REQUIRED:
        if name not in flight:
            raise ValueError(f"flight is missing required column {name!r}")
    f = {k: np.asarray(flight[k], dtype=float) for k in REQUIRED}
    n = len(f["time"])
    if n == 0 or any(len(v) != n for v in f.values()):
        raise ValueError("flight columns must be non-empty and of equal length")
    fig = Figure(figsize=(12, 9))
    axes = fig.subplot_mosaic([["track", "track"], ["side", "side"], ["angles", "controls"]],
                              height_ratios=[1.0, 1.0, 0.9])
    every = max(1, round(0.25 / max(float(np.median(np.diff(f["time"]))) if n > 1 else 0.01,
                                    1e-6)))
    marks = range(0, n, every)
    track, side = axes["track"], axes["side"]
    track.plot(f["x"], f["y"], "k-", lw=1)
    side.plot(f["x"], -f["z"], "k-", lw=1)
    for i in marks:
        tip = 2.0 * _wing_tips(f["phi"][i], f["theta"][i], f["psi"][i])
        colour = "tab:red" if tip[2] > 0 else "tab:blue"  # red: right wing below the left
        track.plot([f["x"][i] - tip[0], f["x"][i] + tip[0]],
                   [f["y"][i] - tip[1], f["y"][i] + tip[1]], "-", color=colour, lw=1.5)
        side.plot([f["x"][i] - tip[0], f["x"][i] + tip[0]],
                  [-f["z"][i] + tip[2], -f["z"][i] - tip[2]], "-", color=colour, lw=1.5)
    track.set_xlabel("north x (m)")
    track.set_ylabel("east y (m)")
    track.set_title("ground track (wing drawn at 2x span every 0.25 s; red: right wing low)")
    track.set_aspect("equal", adjustable="datalim")
    side.set_xlabel("north x (m)")
    side.set_ylabel("height -z (m)")
    side.set_title("side view")
    side.set_aspect("equal", adjustable="datalim")
    ang = axes["angles"]
    for key, label in (("phi", "bank φ"), ("theta", "pitch θ"), ("beta", "sideslip β")):
        ang.plot(f["time"], np.degrees(np.unwrap(f[key]) if key == "phi" else f[key]),
                 label=label)
    ang.set_xlabel("time (s)")
    ang.set_ylabel("deg (bank unwrapped)")
    ctl = axes["controls"]
    for key, label in (("aileron", "aileron"), ("rudder", "rudder"), ("elevator", "elevator")):
        ctl.plot(f["time"], np.degrees(f[key]), label=label)
    ctl.set_xlabel("time (s)")
    ctl.set_ylabel("surface (deg)")
    for ax in axes.values():
        ax.grid(alpha=0.3)
    ang.legend(fontsize=8)
    ctl.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    FigureCanvasAgg(fig)
    fig.savefig(out, dpi=110, metadata={"Software": None})
    return out
