"""Figures of the robustness ladder: one run's results, and groups of runs compared.

Drawn on `matplotlib.figure.Figure` with an Agg canvas (never pyplot) and returned as PNG bytes,
so the caller writes them atomically; no metadata that changes between runs is embedded.
"""

from __future__ import annotations

import io
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

_DPI = 130
# One colour per kind of disturbance, so a reader sees the families of the ladder at once.
KIND_COLOURS = {"calm": "#6b6b6b", "steady": "#1f77b4", "gust": "#8c56b8",
                "turbulence": "#d0492f", "start noise": "#2e9e4f", "mixed": "#222222"}
GROUP_COLOURS = ("#1f77b4", "#e8731a", "#2e9e4f", "#8c56b8", "#d0492f")


def level_kind(level: Mapping[str, Any]) -> str:
    wind = level.get("wind") or {}
    noisy = any(v for v in (level.get("start_noise") or {}).values())
    kinds = [k for k in ("steady", "gust", "turbulence") if k in wind]
    if noisy:
        kinds.append("start noise")
    return kinds[0] if len(kinds) == 1 else ("calm" if not kinds else "mixed")


def _png(fig: Any) -> bytes:
    # heavy
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=_DPI, metadata={"Software": None})
    return buf.getvalue()


def _reward_scale(ax: Any, values: np.ndarray) -> None:
    """Symmetric-log x axis when a -1000 failure would squash the other rewards into a line."""
    lo, hi = float(values.min()), float(values.max())
    rest = np.abs(values[values > -200.0])
    if lo < -200.0 and rest.size:
        top = max(float(rest.max()), 1.0)  # the linear part holds the other rewards
        decade = 10.0 ** np.floor(np.log10(top))
        thresh = next(f * decade for f in (1.0, 2.0, 5.0, 10.0) if f * decade >= top)
        ax.set_xscale("symlog", linthresh=thresh, linscale=2.0)
        ax.set_xlim(lo * 1.6, max(hi, thresh) * 1.3)
    else:
        pad = 0.05 * (hi - lo) or max(abs(hi), 1.0) * 0.1
        ax.set_xlim(min(lo, 0.0) - pad, max(hi, 0.0) + pad)
    ax.axvline(0.0, color="#999999", lw=0.8, zorder=0)


def plot_ladder(result: Mapping[str, Any], episodes: Sequence[Any], title: str = "") -> bytes:
    """Per manoeuvre: success rate per level (bars) and the terminal rewards (box + episodes).

    `episodes` are the flown episodes (objects with `level`, `manoeuvre`, `terminal_reward` and
    `success`), in the order flown."""
    # heavy
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    levels = result["levels"]
    manoeuvres = result["manoeuvres"]
    n = len(levels)
    fig = Figure(figsize=(13.0, 0.8 + (0.42 * n + 1.1) * len(manoeuvres)), layout="constrained")
    axes = fig.subplots(len(manoeuvres), 2, squeeze=False, width_ratios=(1.0, 1.9))
    y = np.arange(n)[::-1]  # first level on top
    colours = [KIND_COLOURS[level_kind(lv)] for lv in levels]
    rng = np.random.default_rng(0)  # fixed jitter: the figure is byte-stable
    for row, m in enumerate(manoeuvres):
        ax_s, ax_r = axes[row]
        stats = [lv["manoeuvres"][m] for lv in levels]
        rates = np.array([s["success_rate"] for s in stats]) * 100.0
        ax_s.barh(y, rates, color=colours, height=0.7)
        for yi, rate, s in zip(y, rates, stats, strict=True):
            inside = rate > 78
            ax_s.text(rate - 1.5 if inside else rate + 1.5, yi,
                      f"{rate:.0f}%  ({s['successes']}/{s['episodes']})", va="center",
                      ha="right" if inside else "left", fontsize=8.5,
                      color="white" if inside else "black")
        ax_s.set_xlim(0, 100)
        ax_s.set_xticks([0, 25, 50, 75, 100])
        ax_s.set_yticks(y, [lv["name"] for lv in levels])
        ax_s.set_ylim(-0.6, n - 0.4)
        ax_s.grid(axis="x", alpha=0.3)
        ax_s.set_xlabel("success rate (%)")
        ax_s.set_title(f"{m}: episodes that succeed", loc="left", fontsize=10.5)

        mine = [[e for e in episodes if e.level == lv["name"] and e.manoeuvre == m]
                for lv in levels]
        per_level = [np.array([e.terminal_reward for e in es], dtype=float) for es in mine]
        wins = [np.array([e.success for e in es], dtype=bool) for es in mine]
        box = ax_r.boxplot(per_level, positions=y, orientation="horizontal", widths=0.6,
                           whis=(0, 100), showfliers=False, patch_artist=True,
                           medianprops={"color": "black", "lw": 1.6})
        for patch, c in zip(box["boxes"], colours, strict=True):
            patch.set_facecolor(c)
            patch.set_alpha(0.25)
            patch.set_edgecolor(c)
        for yi, r, w in zip(y, per_level, wins, strict=True):
            jitter = yi + rng.uniform(-0.22, 0.22, len(r))
            ax_r.scatter(r[w], jitter[w], s=9, color="#1a7f37", zorder=3, lw=0)
            ax_r.scatter(r[~w], jitter[~w], s=12, marker="x", color="#c0392b", zorder=3, lw=0.9)
        _reward_scale(ax_r, np.concatenate(per_level))
        ax_r.set_yticks(y, [])
        ax_r.set_ylim(-0.6, n - 0.4)
        ax_r.grid(axis="x", alpha=0.3)
        ax_r.set_xlabel("terminal reward (box: quartiles, whiskers: min–max)")
        ax_r.set_title(f"{m}: terminal reward of each episode", loc="left", fontsize=10.5)
    handles = [Patch(color=c, label=k) for k, c in KIND_COLOURS.items()
               if any(level_kind(lv) == k for lv in levels)]
    handles += [Line2D([], [], ls="", marker="o", color="#1a7f37", label="episode: success"),
                Line2D([], [], ls="", marker="x", color="#c0392b", label="episode: failure")]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles), frameon=False,
               fontsize=9)
    if title:  # wrapped: a title naming many groups would run off the figure
        fig.suptitle(textwrap.fill(title, 150), fontsize=11.5)
    return _png(fig)


def plot_comparison(groups: Mapping[str, Sequence[Mapping[str, Any]]], title: str = "") -> bytes:
    """Groups of runs (label -> robustness results, one per seed) over the same ladder: per
    manoeuvre the success rate and the median terminal reward per level, the bar the median
    over the group's seeds and each dot one seed."""
    # heavy
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    labels = list(groups)
    first = next(iter(groups.values()))[0]
    names = [lv["name"] for lv in first["levels"]]
    manoeuvres = list(dict.fromkeys(m for rs in groups.values() for r in rs
                                    for m in r["manoeuvres"]))
    n, g = len(names), len(labels)
    fig = Figure(figsize=(13.0, 0.8 + (0.5 * n + 1.1) * len(manoeuvres)), layout="constrained")
    axes = fig.subplots(len(manoeuvres), 2, squeeze=False)
    y = np.arange(n)[::-1].astype(float)
    h = 0.8 / g
    for row, m in enumerate(manoeuvres):
        ax_s, ax_r = axes[row]
        for gi, label in enumerate(labels):
            off = y + 0.4 - h * (gi + 0.5)
            colour = GROUP_COLOURS[gi % len(GROUP_COLOURS)]
            for ax, key in ((ax_s, "success_rate"), (ax_r, "median")):
                per_seed = [[_value(r, name, m, key) for r in groups[label]] for name in names]
                med = [np.median([v for v in vs if v is not None]) if any(
                    v is not None for v in vs) else np.nan for vs in per_seed]
                scale = 100.0 if key == "success_rate" else 1.0
                ax.barh(off, np.array(med) * scale, height=h * 0.9, color=colour, alpha=0.75)
                if key == "success_rate":
                    for yi, v in zip(off, med, strict=True):
                        if np.isfinite(v):
                            ax.text(101.5, yi, f"{v * scale:.0f}%", va="center", fontsize=8,
                                    color=colour)  # a column of numbers, clear of the dots
                for yi, vs in zip(off, per_seed, strict=True):
                    pts = [v * scale for v in vs if v is not None]
                    ax.scatter(pts, [yi] * len(pts), s=10, color="black", zorder=3, lw=0)
        for ax in (ax_s, ax_r):
            ax.set_yticks(y, names if ax is ax_s else [])
            ax.set_ylim(-0.6, n - 0.4)
            ax.grid(axis="x", alpha=0.3)
        ax_s.set_xlim(0, 111)
        ax_s.set_xticks([0, 20, 40, 60, 80, 100])
        ax_s.axvline(100.0, color="#999999", lw=0.8)
        ax_s.set_xlabel("success rate (%)")
        ax_s.set_title(f"{m}: success rate", loc="left", fontsize=10.5)
        vals = np.array([v for label in labels for r in groups[label] for name in names
                         if (v := _value(r, name, m, "median")) is not None])
        if vals.size:
            _reward_scale(ax_r, vals)
        ax_r.set_xlabel("median terminal reward")
        ax_r.set_title(f"{m}: median terminal reward", loc="left", fontsize=10.5)
    handles = [Patch(color=GROUP_COLOURS[i % len(GROUP_COLOURS)], alpha=0.75,
                     label=f"{label} (bar: median of {len(groups[label])} run"
                           f"{'s' * (len(groups[label]) > 1)}; dot: one run)")
               for i, label in enumerate(labels)]
    fig.legend(handles=handles, loc="outside lower center", ncols=_legend_columns(handles),
               frameon=False, fontsize=9)
    if title:  # wrapped: a title naming many groups would run off the figure
        fig.suptitle(textwrap.fill(title, 150), fontsize=11.5)
    return _png(fig)


def _legend_columns(handles: list[Any], width_chars: int = 120) -> int:
    """Side by side while the labels fit the figure's width, else one per row (long group
    names were clipped at the edges)."""
    total = sum(len(h.get_label()) + 6 for h in handles)
    return len(handles) if total <= width_chars else 1


def _value(result: Mapping[str, Any], level: str, manoeuvre: str, key: str) -> float | None:
    for lv in result["levels"]:
        if lv["name"] == level and manoeuvre in lv["manoeuvres"]:
            s = lv["manoeuvres"][manoeuvre]
            return s["success_rate"] if key == "success_rate" else s["terminal_reward"][key]
    return None
