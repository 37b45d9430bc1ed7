"""A sweep's results, made from its folder alone: trials.csv, summary.md and figures.

Every number comes from the trial run folders: `metadata.json` (steps, wall time, steps/s),
`eval/summary.json` (the deterministic evaluation after training: terminal reward, success, end
reason), the evaluation curve during training and, for trials ASHA stopped, their record. The
sweep file only says which keys were searched. Rerunning it on the same folders gives the same
bytes.
"""

from __future__ import annotations

import csv
import io
import json
import os
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .sweep import FINISHED, STOPPED, Sweep, read_curve, trial_state, trial_values, trials_folder


@dataclass
class TrialResult:
    name: str
    label: str
    config_id: str
    seed: int
    values: dict[str, Any]
    state: str
    terminal_reward: float | None = None
    success: float | None = None
    end_reason: str = ""
    steps: int | None = None
    wall_time_s: float | None = None
    steps_per_s: float | None = None
    curve: list[dict[str, float]] = field(default_factory=list)


def _json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def collect(sweep: Sweep, out: Path) -> list[TrialResult]:
    """One entry per trial folder (named <label>-<config id>-s<seed>), sorted by name."""
    from ..training.train import RunError, load_run_config

    results = []
    folder = trials_folder(out)
    for path in sorted(folder.iterdir()) if folder.is_dir() else []:
        parts = path.name.rsplit("-", 2)
        if len(parts) != 3 or not parts[2].startswith("s") or not parts[2][1:].isdigit():
            continue
        try:
            cfg = load_run_config(path)
        except RunError:
            continue  # never got as far as writing its config
        r = TrialResult(path.name, parts[0], parts[1], int(parts[2][1:]),
                        trial_values(cfg, list(sweep.space)), trial_state(path),
                        curve=read_curve(path))
        meta = _json(path / "metadata.json")
        r.steps = meta.get("timesteps_done")
        r.wall_time_s = meta.get("wall_time_s")
        if r.wall_time_s is not None:
            r.wall_time_s += meta.get("wall_time_s_before_resume", 0.0)
        r.steps_per_s = meta.get("steps_per_s")
        summary = _json(path / "eval" / "summary.json").get("manoeuvres", {})
        if r.state == FINISHED and summary:
            firsts = [m["first_episode"] for m in summary.values()]
            r.terminal_reward = statistics.fmean(m["terminal_reward_mean"]
                                                 for m in summary.values())
            r.success = statistics.fmean(float(f.get("success", False)) for f in firsts)
            r.end_reason = "; ".join(f"{name}: {m['first_episode']['end_reason']}"
                                     for name, m in summary.items()) if len(summary) > 1 \
                else firsts[0]["end_reason"]
        elif r.state == STOPPED and r.curve:
            r.steps = int(r.curve[-1]["timesteps"])
            r.end_reason = "stopped early (ASHA)"
        results.append(r)
    return results


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.{digits}f}" if abs(v) >= 1e-2 or v == 0 else f"{v:.3g}"
    return str(v)


def trials_csv(sweep: Sweep, results: list[TrialResult]) -> str:
    keys = list(sweep.space)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["trial", "run", "config", "seed", *keys, "state", "terminal_reward", "success",
                "end_reason", "steps", "wall_time_s", "steps_per_s"])
    for r in results:
        w.writerow([r.name, r.label, r.config_id, r.seed,
                    *(json.dumps(r.values[k]) if isinstance(r.values[k], list) else r.values[k]
                      for k in keys),
                    r.state, "" if r.terminal_reward is None else repr(r.terminal_reward),
                    "" if r.success is None else repr(r.success), r.end_reason,
                    "" if r.steps is None else r.steps,
                    "" if r.wall_time_s is None else r.wall_time_s,
                    "" if r.steps_per_s is None else r.steps_per_s])
    return buf.getvalue()


@dataclass
class Group:
    label: str
    config_id: str
    values: dict[str, Any]
    trials: list[TrialResult]

    @property
    def finished(self) -> list[TrialResult]:
        return [t for t in self.trials if t.state == FINISHED and t.terminal_reward is not None]

    def rewards(self) -> list[float]:
        return [float(t.terminal_reward) for t in self.finished]  # type: ignore[arg-type]

    def success_rate(self) -> float | None:
        done = self.finished
        return statistics.fmean(float(t.success or 0.0) for t in done) if done else None


def groups(results: list[TrialResult], mode: str = "max") -> list[Group]:
    """Trials grouped by configuration, best first (success rate, then median reward)."""
    by: dict[tuple[str, str], Group] = {}
    for r in results:
        by.setdefault((r.label, r.config_id), Group(r.label, r.config_id, r.values, [])) \
            .trials.append(r)
    sign = 1.0 if mode == "max" else -1.0

    def key(g: Group) -> tuple:
        rew = g.rewards()
        return (g.label, -(g.success_rate() or 0.0),
                -sign * statistics.median(rew) if rew else float("inf"), g.config_id)

    return sorted(by.values(), key=key)


def _quartiles(xs: list[float]) -> tuple[float, float, float]:
    q1, med, q3 = np.percentile(np.asarray(xs), [25, 50, 75])
    return float(q1), float(med), float(q3)


def _values_text(values: dict[str, Any]) -> str:
    def show(v: Any) -> str:  # trials.csv has the full values
        return f"{v:.4g}" if isinstance(v, float) else json.dumps(v)

    return ", ".join(f"{k} = {show(v)}" for k, v in values.items()) or "(as the run)"


def summary_md(sweep: Sweep, results: list[TrialResult], figures: list[str]) -> str:
    gs = groups(results, sweep.mode)
    states = [r.state for r in results]
    lines = [f"# Sweep {sweep.name}", ""]
    if sweep.description:
        lines += [sweep.description, ""]
    lines += [
        f"Runs {', '.join(b.label for b in sweep.bases)}; seeds {', '.join(map(str, sweep.seeds))}"
        f"; {sweep.method} search over {', '.join(sweep.space) or 'nothing'}; metric "
        f"{sweep.metric} ({sweep.mode}). Trials: {states.count(FINISHED)} finished, "
        f"{states.count(STOPPED)} stopped early, "
        f"{len(states) - states.count(FINISHED) - states.count(STOPPED)} unfinished, of "
        f"{sweep.planned_trials()} planned.",
        "",
        "Terminal reward and success are the deterministic evaluation after training from the "
        "published start (for several manoeuvres: the mean over them; success counts each "
        "manoeuvre on its own). Wall time is the median per finished trial.",
        "",
        "| run | config | searched values | seeds finished | success rate | median | "
        "Q1 – Q3 | best | wall time |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for g in gs:
        rew, done = g.rewards(), g.finished
        seeds = ", ".join(str(t.seed) for t in sorted(done, key=lambda t: t.seed)) or "none"
        stopped = sum(t.state == STOPPED for t in g.trials)
        seeds += f" (+{stopped} stopped early)" if stopped else ""
        if rew:
            q1, med, q3 = _quartiles(rew)
            best = max(rew) if sweep.mode == "max" else min(rew)
            wall = statistics.median(float(t.wall_time_s or 0.0) for t in done) / 60
            stats = [f"{g.success_rate():.0%}", f"{med:.3f}", f"{q1:.3f} – {q3:.3f}",
                     f"{best:.3f}", f"{wall:.1f} min"]
        else:
            stats = ["", "", "", "", ""]
        lines.append(f"| {g.label} | {g.config_id} | {_values_text(g.values)} | "
                     f"{seeds} | {' | '.join(stats)} |")
    lines.append("")
    for fig in figures:
        lines.append(f"![{Path(fig).stem}](figures/{Path(fig).name})")
    return "\n".join(lines) + "\n"


def _label(g: Group) -> str:
    text = _values_text(g.values)
    return f"{g.config_id}: {text}" if len(text) < 60 else f"{g.config_id}: {text[:57]}..."


def _save(fig: Any, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, dpi=120, format="png", metadata={"Software": None})
    os.replace(tmp, path)


def plot_curves(sweep: Sweep, gs: list[Group], path: Path) -> bool:
    """The evaluation metric against steps per configuration: median and quartiles over seeds;
    one panel per base run that has evaluated at least once."""
    from matplotlib.figure import Figure

    labels = sorted({g.label for g in gs if any(t.curve for t in g.trials)})
    if not labels:
        return False
    fig = Figure(figsize=(8, 3.6 * len(labels)), layout="constrained")
    axes = fig.subplots(len(labels), 1, squeeze=False)[:, 0]
    for ax, label in zip(axes, labels, strict=True):
        for g in (g for g in gs if g.label == label):
            curves = [t.curve for t in g.trials if t.curve]
            if not curves:
                continue
            steps = np.unique(np.concatenate([[r["timesteps"] for r in c] for c in curves]))
            ys = np.full((len(curves), len(steps)), np.nan)
            for i, c in enumerate(curves):
                x = np.array([r["timesteps"] for r in c])
                y = np.array([r[sweep.metric] for r in c])
                inside = steps <= x[-1]
                ys[i, inside] = np.interp(steps[inside], x, y)
            med = np.nanmedian(ys, axis=0)
            line, = ax.plot(steps, med, label=f"{_label(g)} ({len(curves)} seeds)")
            if len(curves) > 1:
                lo, hi = np.nanpercentile(ys, [25, 75], axis=0)
                ax.fill_between(steps, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
        ax.set_title(f"{label}: {sweep.metric} of the evaluation during training "
                     "(median, quartiles over seeds)", fontsize=9)
        ax.set_xlabel("steps")
        ax.set_ylabel(sweep.metric)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    _save(fig, path)
    return True


def plot_finals(sweep: Sweep, gs: list[Group], path: Path) -> bool:
    """The terminal reward of each finished seed per configuration, with the median."""
    from matplotlib.figure import Figure

    labels = sorted({g.label for g in gs if g.rewards()})
    if not labels:
        return False
    fig = Figure(figsize=(8, 3.6 * len(labels)), layout="constrained")
    axes = fig.subplots(len(labels), 1, squeeze=False)[:, 0]
    for ax, label in zip(axes, labels, strict=True):
        row = [g for g in gs if g.label == label and g.rewards()]
        for i, g in enumerate(row):
            done = g.finished
            ys = [float(t.terminal_reward) for t in done]  # type: ignore[arg-type]
            xs = i + np.linspace(-0.15, 0.15, len(ys)) if len(ys) > 1 else [i]
            colours = ["tab:green" if (t.success or 0) >= 1 else "tab:red" for t in done]
            ax.scatter(xs, ys, c=colours, s=18, zorder=3)
            ax.hlines(statistics.median(ys), i - 0.3, i + 0.3, color="black")
        ax.set_xticks(range(len(row)), [g.config_id for g in row], rotation=45, fontsize=7)
        ax.set_title(f"{label}: terminal reward per seed (green: success), median bar",
                     fontsize=9)
        ax.set_ylabel("terminal reward")
        ax.grid(alpha=0.3, axis="y")
    _save(fig, path)
    return True


def _write(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def write_report(sweep: Sweep, out: Path) -> list[Path]:
    """Write trials.csv, summary.md and figures/*.png into the sweep folder ``out``."""
    results = collect(sweep, out)
    gs = groups(results, sweep.mode)
    figures_dir = out / "figures"
    figures_dir.mkdir(parents=True, exist_ok=True)
    figures = []
    for name, plot in (("learning_curves.png", plot_curves), ("final_rewards.png", plot_finals)):
        if plot(sweep, gs, figures_dir / name):
            figures.append(f"figures/{name}")
    _write(out / "trials.csv", trials_csv(sweep, results))
    _write(out / "summary.md", summary_md(sweep, results, figures))
    return [out / "trials.csv", out / "summary.md", *(out / f for f in figures)]
