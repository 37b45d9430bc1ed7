"""Figures of flown trajectories: side view, time traces, and small frames for env rendering.

Everything is drawn on ``matplotlib.figure.Figure`` with an explicit Agg canvas, never through
pyplot: no global backend is chosen or changed, no figure manager leaks memory, and importing this
module stays cheap (matplotlib is imported on first use).
"""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from jsbsim_mxs.files import atomic_path
from jsbsim_mxs.flight.trajectory import pitch_of

# Side profile of the aircraft in body axes (x forward, z down, metres, origin at the reference
# point), 1 m long like the MXS2: fuselage with canopy and fin on top, wing and tailplane sections.
_FUSELAGE = np.array([
    (0.34, 0.00), (0.30, 0.07), (0.10, 0.09), (-0.10, 0.07), (-0.58, 0.025), (-0.66, 0.00),
    (-0.66, -0.24), (-0.56, -0.24), (-0.42, -0.04), (-0.10, -0.06), (0.02, -0.12), (0.15, -0.12),
    (0.24, -0.06), (0.32, -0.04),
])  # fmt: skip
_WING = np.array([
    (0.14, 0.01), (0.11, -0.015), (0.03, -0.03), (-0.10, -0.005), (-0.10, 0.01), (0.03, 0.03),
    (0.11, 0.03),
])  # fmt: skip
_TAILPLANE = np.array([(-0.50, 0.0), (-0.53, -0.015), (-0.66, -0.005), (-0.66, 0.01)])
_SHAPES = ((_FUSELAGE, 0.8), (_WING, 1.0), (_TAILPLANE, 1.0))  # (outline, opacity)
_AIRCRAFT_LENGTH = 1.0
_SIDE_COLUMNS = ("time", "x", "z")
_TRACE_COLUMNS = ("time", "x", "z", "u", "w", "alpha", "q", "elevator", "throttle")
_DPI = 150


def _require(traj: Mapping[str, Any], names: Sequence[str]) -> int:
    for name in names:
        if name not in traj:
            raise ValueError(f"trajectory is missing required column {name!r}")
    if "pitch" not in traj and not ("qy" in traj and "qw" in traj):
        raise ValueError("trajectory is missing required column 'pitch' (or 'qy' and 'qw')")
    n = len(traj["time"])
    if n == 0:
        raise ValueError("trajectory has no rows")
    for name in (*names, "pitch", "qy", "qw", "reward", "segment", "manoeuvre"):
        if name in traj and len(traj[name]) != n:
            raise ValueError(f"column {name!r} has {len(traj[name])} rows, 'time' has {n}")
    return n


def _outline(x: float, z: float, theta: float, scale: float, shape: np.ndarray) -> np.ndarray:
    """Body-axis outline to world (x, z): pitch θ up turns the nose toward -z (up on the page)."""
    c, s = np.cos(theta), np.sin(theta)
    xb, zb = shape[:, 0] * scale, shape[:, 1] * scale
    return np.column_stack((x + xb * c + zb * s, z - xb * s + zb * c))


def _segments(traj: Mapping[str, Any]) -> list[tuple[int, int, str]]:
    """(start, stop, label) runs of constant ``segment``; one run for the whole flight if absent."""
    n = len(traj["time"])
    if "segment" not in traj:
        return [(0, n, "flight")]
    seg = np.asarray(traj["segment"])
    cuts = [0, *(np.flatnonzero(seg[1:] != seg[:-1]) + 1).tolist(), n]
    runs = []
    for a, b in itertools.pairwise(cuts):
        name = str(traj["manoeuvre"][a]) if "manoeuvre" in traj else ""
        runs.append((a, b, name or f"segment {int(seg[a])}"))
    return runs


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    """Save atomically: a temporary file beside `path`, renamed over it once complete."""
    # heavy
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    out = Path(path)
    FigureCanvasAgg(fig)
    with atomic_path(out, suffix=out.suffix) as tmp:
        fig.savefig(tmp, dpi=_DPI, format=out.suffix[1:] or "png")
    return out


def plot_side_view(
    traj: Mapping[str, np.ndarray],
    path: str | os.PathLike[str],
    *,
    waypoints: Sequence[tuple[float, float]] | None = None,
    obstacles: Sequence[tuple[float, float, float, float]] | None = None,
    title: str | None = None,
    silhouette_every: float = 0.25,
) -> Path:
    """Flight path in the x–z plane (z down the page, equal scales) with pitch silhouettes."""
    # heavy
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon, Rectangle

    _require(traj, _SIDE_COLUMNS)
    t = np.asarray(traj["time"], dtype=float)
    x = np.asarray(traj["x"], dtype=float)
    z = np.asarray(traj["z"], dtype=float)
    theta = pitch_of(traj)

    # Extent over everything drawn, so the silhouette size and figure shape suit the picture.
    xs, zs = [x], [z]
    for wx, wz in waypoints or ():
        xs.append(np.array([wx]))
        zs.append(np.array([wz]))
    for x0, z0, x1, z1 in obstacles or ():
        xs.append(np.array([x0, x1]))
        zs.append(np.array([z0, z1]))
    allx, allz = np.concatenate(xs), np.concatenate(zs)
    span_x, span_z = np.ptp(allx), np.ptp(allz)
    extent = max(span_x, span_z, 5.0)
    scale = max(1.0, 0.045 * extent / _AIRCRAFT_LENGTH)
    height = float(np.clip(7.0 * (span_z + 0.15 * extent) / (span_x + 0.15 * extent), 2.8, 7.5))

    fig = Figure(figsize=(7.0, height + 0.8))
    ax = fig.add_subplot()
    for i, (x0, z0, x1, z1) in enumerate(obstacles or ()):
        ax.add_patch(Rectangle(
            (min(x0, x1), min(z0, z1)), abs(x1 - x0), abs(z1 - z0), facecolor="0.7",
            edgecolor="0.4", hatch="//", zorder=1, label="obstacle" if i == 0 else None,
        ))  # fmt: skip

    runs = _segments(traj)
    for k, (a, b, label) in enumerate(runs):
        colour = f"C{k % 10}"
        stop = min(b + 1, len(x))  # include the next segment's first point: no gap in the line
        label = label if len(runs) > 1 else "flight path"
        ax.plot(x[a:stop], z[a:stop], color=colour, lw=1.3, zorder=3, label=label)
        if silhouette_every and silhouette_every > 0:
            marks = np.arange(t[a], t[b - 1] + 1e-9, silhouette_every)
            idx = np.unique(np.clip(np.searchsorted(t, marks), a, b - 1))
            for i in idx:
                for shape, opacity in _SHAPES:
                    ax.add_patch(Polygon(
                        _outline(x[i], z[i], theta[i], scale, shape), closed=True,
                        facecolor=colour, edgecolor="0.1", lw=0.6, alpha=opacity, zorder=4,
                    ))  # fmt: skip

    ax.plot(x[0], z[0], "o", ms=7, mfc="white", mec="k", mew=1.5, zorder=6, label="start")
    ax.plot(x[-1], z[-1], "s", ms=7, mfc="k", mec="k", zorder=6, label="end")
    if waypoints:
        wp = np.asarray(waypoints, dtype=float).reshape(-1, 2)
        ax.plot(wp[:, 0], wp[:, 1], "X", ms=9, color="crimson", mec="k", mew=0.6, zorder=5,
                ls="none", label="waypoint")  # fmt: skip
        for j, (wx, wz) in enumerate(wp, start=1):
            ax.annotate(f"WP{j}", (wx, wz), xytext=(6, -10), textcoords="offset points",
                        fontsize=8, color="crimson", zorder=6)  # fmt: skip

    ax.set_aspect("equal", adjustable="datalim")
    ax.invert_yaxis()  # z is down: larger z lower on the page
    ax.set_xlabel("x (m)")
    ax.set_ylabel("z (m, down)")
    ax.grid(True, lw=0.5, alpha=0.5)
    ax.legend(fontsize=8, loc="best", framealpha=0.85)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    return _save(fig, path)


def trace_panels(traj: Mapping[str, np.ndarray]) -> list[tuple[np.ndarray, str]]:
    """The panels of `plot_traces`, top to bottom: (values, label). A 6-DoF flight (one with an
    Euler ``theta`` column) shows its Euler pitch: the planar pitch of the longitudinal flights
    (the nose's angle in the x-z plane, continuous through the vertical) turns to ±90° whenever
    the heading does, as in a spin recovery that ends flying east."""
    _require(traj, _TRACE_COLUMNS)
    col = {name: np.asarray(traj[name], dtype=float) for name in _TRACE_COLUMNS}
    if "theta" in traj:
        pitch = (np.degrees(np.asarray(traj["theta"], dtype=float)), "θ, Euler (deg)")
    else:
        pitch = (np.degrees(pitch_of(traj)), "θ (deg)")
    panels: list[tuple[np.ndarray, str]] = [
        (col["x"], "x (m)"),
        (col["z"], "z (m, down)"),
        (col["u"], "u (m/s)"),
        (col["w"], "w (m/s)"),
        pitch,
        (np.degrees(col["alpha"]), "α (deg)"),
        (np.degrees(col["q"]), "q (deg/s)"),
        (np.degrees(col["elevator"]), "elevator (deg)"),
        (col["throttle"], "throttle (0..1)"),
    ]
    reward = np.asarray(traj.get("reward", np.zeros(1)), dtype=float)
    if np.any(reward != 0):
        panels.append((reward, "reward"))
    return panels


def plot_traces(
    traj: Mapping[str, np.ndarray], path: str | os.PathLike[str], *, title: str | None = None
) -> Path:
    """Stacked time traces of position, velocity, attitude, rate, controls (and reward)."""
    # heavy
    from matplotlib.figure import Figure

    panels = trace_panels(traj)
    t = np.asarray(traj["time"], dtype=float)
    fig = Figure(figsize=(7.0, 1.3 * len(panels) + 0.5))
    axes = fig.subplots(len(panels), 1, sharex=True)
    runs = _segments(traj)
    # A segment starts at the beginning of its first step, the end time of the previous row.
    changes = [t[a - 1] for a, _, _ in runs[1:]]
    for ax, (values, label) in zip(axes, panels, strict=True):
        ax.plot(t, values, lw=1.2, color="C0")
        if label == "reward":  # rewards are often paid on single steps: mark them
            paid = values != 0
            ax.plot(t[paid], values[paid], "o", ms=3.5, color="C3")
        ax.set_ylabel(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.5, alpha=0.5)
        for tc in changes:
            ax.axvline(tc, color="0.3", ls="--", lw=0.9)
    axes[8].set_ylim(-0.05, 1.05)  # throttle: show the full range
    if len(runs) > 1:
        # Name each segment above the top panel, centred on its time span.
        starts = [t[0], *changes]
        ends = [*changes, t[-1]]
        for (_, _, label), t0, t1 in zip(runs, starts, ends, strict=True):
            axes[0].text(0.5 * (t0 + t1), 1.02, label, transform=axes[0].get_xaxis_transform(),
                         ha="center", va="bottom", fontsize=8)  # fmt: skip
    axes[-1].set_xlabel("time (s)", fontsize=9)
    if t[-1] > t[0]:  # a small margin keeps end-of-episode reward markers inside the frame
        pad = 0.01 * (t[-1] - t[0])
        axes[-1].set_xlim(t[0] - pad, t[-1] + pad)
    fig.align_ylabels(axes)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout(h_pad=0.3)
    return _save(fig, path)


_FRAME_LOCK = threading.Lock()
_FRAME_CACHE: dict[tuple[int, int], dict[str, Any]] = {}
_FRAME_HALF_WIDTH = 20.0  # m either side of the aircraft
_FRAME_SCALE = 5.0  # silhouette drawn 5x life size so its attitude reads at 240 px


def _frame_artists(width: int, height: int) -> dict[str, Any]:
    """One Figure, canvas and set of artists per image size, reused for every frame."""
    # heavy
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon
    from matplotlib.ticker import MultipleLocator

    dpi = 100
    # The +0.5 px guards against the canvas truncating e.g. 28.999999 px down to 28.
    fig = Figure(figsize=((width + 0.5) / dpi, (height + 0.5) / dpi), dpi=dpi, facecolor="#dbe9f6")
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0), facecolor="#dbe9f6")
    ax.xaxis.set_major_locator(MultipleLocator(5.0))
    ax.yaxis.set_major_locator(MultipleLocator(5.0))
    ax.tick_params(length=0, labelbottom=False, labelleft=False)
    ax.grid(True, color="white", lw=0.8)
    for spine in ax.spines.values():
        spine.set_visible(False)
    ax.axhline(0.0, color="0.55", ls="--", lw=0.8)  # start altitude
    (trail,) = ax.plot([], [], color="#1f5fa8", lw=1.2)
    body = ax.add_patch(Polygon(_FUSELAGE, closed=True, fc="#d9541e", ec="k", lw=0.6, zorder=3))
    wing = ax.add_patch(Polygon(_WING, closed=True, fc="#7a2a0b", ec="k", lw=0.4, zorder=4))
    return {"canvas": canvas, "ax": ax, "trail": trail, "body": body, "wing": wing}


def render_frame(
    x: float,
    z: float,
    theta: float,
    *,
    history: np.ndarray | Sequence[tuple[float, float]] | None = None,
    width: int = 240,
    height: int = 160,
) -> np.ndarray:
    """A (height, width, 3) uint8 side view centred on the aircraft, ±20 m across, z down."""
    width, height = int(width), int(height)
    if width < 8 or height < 8:
        raise ValueError(f"frame size {width}x{height} is too small")
    with _FRAME_LOCK:
        art = _FRAME_CACHE.get((width, height))
        if art is None:
            art = _FRAME_CACHE[(width, height)] = _frame_artists(width, height)
        half_z = _FRAME_HALF_WIDTH * height / width  # equal scales: the silhouette is not skewed
        art["ax"].set_xlim(x - _FRAME_HALF_WIDTH, x + _FRAME_HALF_WIDTH)
        art["ax"].set_ylim(z + half_z, z - half_z)  # inverted: z down the image
        pts = np.empty((0, 2)) if history is None else np.asarray(history, dtype=float)
        art["trail"].set_data(pts.reshape(-1, 2)[:, 0], pts.reshape(-1, 2)[:, 1])
        art["body"].set_xy(_outline(x, z, theta, _FRAME_SCALE, _FUSELAGE))
        art["wing"].set_xy(_outline(x, z, theta, _FRAME_SCALE, _WING))
        canvas = art["canvas"]
        canvas.draw()
        image = np.asarray(canvas.buffer_rgba())[:height, :width, :3].copy()
    return image
