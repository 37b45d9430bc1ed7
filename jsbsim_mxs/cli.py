"""`jsbsim-mxs`: the command line. Each subcommand's --help says what it does.

Length: one room, the dispatcher with the commands of the aircraft, flight and policy stages
(each a short `cmd_*` over its stage's module); the training commands are in `train_cli`, the
sweep's in `tune.sweep_cli`, the reports' in `reports`.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
import tempfile
from pathlib import Path
from typing import Any

from lxml import etree

from . import manoeuvres as api
from .aero import lateral_fit, xml
from .aero.fits import FitsError, default_fits_path, load_fits
from .deploy import pretrained
from .deploy.export import ExportError, check_export_folder, export_run, parse_formats
from .deploy.pretrained import PretrainedError
from .evaluation import bench
from .files import (
    OutputError,
    check_output,
    check_output_folder,
    make_folder,
    read_input_text,
    temp_name,
    write_all,
    write_atomic,
)
from .flight import fidelity, replay, trajectory
from .flight.replay import ReplayError
from .flight.scenario import ScenarioError, run_scenario, scenario_names
from .flight.sim import SimulationError, Simulator, Start
from .flight.trajectory import TrajectoryError
from .flight.trim import TrimError, find_trim
from .manoeuvres import ManoeuvreError
from .missions.cli import add_mission_commands
from .paths import jsbsim_root
from .plots import lateral_plots
from .policy import PolicyError
from .reports import add_results_command
from .train_cli import add_training_commands
from .training.config import ConfigError
from .training.runs import RunError
from .tune.sweep import SweepError
from .tune.sweep_cli import add_sweep_command
from .usage import UsageError
from .version import __version__

EPILOG = """examples:
  jsbsim-mxs generate --check          are the committed aircraft files up to date?
  jsbsim-mxs fit-lateral --data ../shared/wind_tunnel/mxs2_lateral.csv --write
  jsbsim-mxs trim --airspeed 15        the JSBSim model's level-flight trim
  jsbsim-mxs replay controls.csv --out states.csv
  jsbsim-mxs scenario mxs2_doublet --out scenarios   a stock JSBSim scenario's CSV
  jsbsim-mxs validate                  JSBSim against the reference equations
  jsbsim-mxs bench --json              simulator and environment speed
  jsbsim-mxs train --preset E          train the paper's climb agent (run E)
  jsbsim-mxs train --resume runs/NAME  continue after Ctrl-C, a crash or kill -9
  jsbsim-mxs status runs/NAME          status, steps saved, wall time, best model
  jsbsim-mxs evaluate runs/NAME        fly it again, write CSV, summary and figures
  jsbsim-mxs link runs/G --sequence descent,hover
  jsbsim-mxs robustness runs/NAME    success and reward over a ladder of wind and start noise
  jsbsim-mxs export runs/NAME --out exported/NAME   ONNX, numpy and C controller
  jsbsim-mxs evaluate runs/NAME --policy exported/NAME   fly the export, no torch
  jsbsim-mxs manoeuvres examples/perch.py:Perch   a manoeuvre's parameters
  jsbsim-mxs sweep my_sweep.toml       many seeds and settings on Ray Tune, resumable
  jsbsim-mxs results seed-table --name E runs/E-s*   result tables (results --help lists them)
  jsbsim-mxs autopilot                 the classical autopilot's margins, steps, turbulence
  jsbsim-mxs mission examples/mission_climb.toml --level "turbulence light" --episodes 50
  jsbsim-mxs recoverability E-robust   can the autopilot recover the agent's ends?
"""


def _number(option: str, value: float, lo: float, hi: float, unit: str = "") -> float:
    """`value` if finite and within lo..hi, else a UsageError naming the option."""
    if not (math.isfinite(value) and lo <= value <= hi):
        raise UsageError(f"{option} must be a number in {lo:g}..{hi:g}{unit}, got {value!r}")
    return value


def _check_finite(files: dict[Path, bytes]) -> None:
    """Every number in the generated XML is finite: fits that pass their checks could still
    overflow a table to inf or NaN, and JSBSim would then abort every later command."""

    for path, content in files.items():
        root = etree.fromstring(content)
        for el in root.iter():
            if not isinstance(el.tag, str):
                continue  # comments carry the description, not numbers
            for token in (el.text or "").replace(",", " ").split():
                try:
                    bad = not math.isfinite(float(token))
                except ValueError:
                    continue
                if bad:
                    raise UsageError(f"{path.name}: <{el.tag}> (line {el.sourceline}) would hold "
                                     f"{token}: the fits overflow; nothing was written")


def cmd_generate(args: argparse.Namespace) -> int:
    fits = load_fits(args.fits)
    root = Path(args.root) if args.root else jsbsim_root()
    if root.exists() and not root.is_dir():
        raise UsageError(f"--root {root}: is not a folder")
    if args.check:
        files = xml.generated_files(fits, root)
        _check_finite(files)
        stale = [p for p, c in files.items() if not p.is_file() or p.read_bytes() != c]
        for p in stale:
            print(f"stale: {p} (run `jsbsim-mxs generate` to regenerate)", file=sys.stderr)
        obsolete = [p for p in xml.obsolete_files(fits, root) if p.exists()]
        for p in obsolete:
            print(f"obsolete: {p} (run `jsbsim-mxs generate` to remove it)", file=sys.stderr)
        if stale or obsolete:
            return 1
        print(f"up to date: {len(files)} files match {fits.path.name} ({fits.sha256[:12]})")
        return 0
    # A root that cannot be created fails now, not after the build; if anything fails later,
    # the folder made here goes again.
    made = [f for f in (root, *root.parents) if not f.exists()]
    make_folder(root)
    try:
        files = xml.generated_files(fits, root)  # everything is built before anything is written
        _check_finite(files)
        changed = {p: c for p, c in files.items() if not (p.is_file() and p.read_bytes() == c)}
        write_all(changed)  # every destination checked and staged first: all files or none
    except BaseException:
        for folder in made:  # innermost first
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    for path, content in files.items():
        if path in changed:
            print(f"wrote     {path} ({len(content):,} bytes)")
        else:
            print(f"unchanged {path}")
    for path in xml.obsolete_files(fits, root):
        if path.exists():
            path.unlink()
            print(f"removed   {path} (this aircraft has no lateral model)")
    return 0


def cmd_fit_lateral(args: argparse.Namespace) -> int:
    data = Path(args.data) if args.data else lateral_fit.default_data_path()
    if not args.data and not data.is_file():
        raise UsageError(f"no --data given and the shared tunnel file {data} is not there")
    fits_path = Path(args.fits) if args.fits else default_fits_path()
    fits = load_fits(fits_path)
    if args.out_figures is not None:  # refused now, not after the fit

        check_output_folder(args.out_figures)

    def progress(iteration: int, cost: float) -> None:
        print(f"  iteration {iteration:3d}: weighted cost {cost:.6g}", file=sys.stderr, flush=True)

    try:
        report = lateral_fit.run(fits, data, progress=progress)
    except lateral_fit.LateralDataError as exc:
        raise UsageError(str(exc)) from None
    print(json.dumps(report.as_dict(), indent=1) if args.json
          else lateral_fit.format_report(report))
    if args.out_figures:
        target = lateral_fit.target_coefficients(report.data, fits)
        for path in lateral_plots.draw_all(report.result.model, report.data, target,
                                           report.screening.keep, Path(args.out_figures)):
            print(f"wrote {path}", file=sys.stderr)
    if args.write:
        alpha = fits.published_trim(15.0).alpha_deg
        section = lateral_fit.toml_section(report.params, data.name, alpha)

        old = read_input_text(fits_path)
        try:
            text = lateral_fit.replace_section(old, section)
        except lateral_fit.LateralDataError as exc:
            raise UsageError(f"--write: {fits_path}: {exc}") from None
        load_check = temp_name(fits_path, ".toml")
        try:  # the new file must load before it replaces the old one
            load_check.write_text(text, encoding="utf-8")
            load_fits(load_check)
        except FitsError as exc:  # named as the file it would have become, not the temporary
            raise UsageError(f"--write: {str(exc).replace(str(load_check), str(fits_path))} (in "
                             "the file as it would be written; nothing was written)") from None
        finally:
            load_check.unlink(missing_ok=True)
        if text == old:
            print(f"unchanged {fits_path}", file=sys.stderr)
        else:
            write_atomic(fits_path, text)
            print(f"wrote {fits_path} [lateral]; run `jsbsim-mxs generate` to rebuild the "
                  "aircraft", file=sys.stderr)
    return 0


def cmd_trim(args: argparse.Namespace) -> int:
    fits = load_fits(args.fits)
    t = find_trim(Simulator(), args.airspeed)
    published = next((p for p in fits.trim if math.isclose(p.airspeed_mps, args.airspeed)), None)
    rows = [("alpha (deg)", math.degrees(t.alpha), published and published.alpha_deg),
            ("elevator (deg)", math.degrees(t.elevator), published and published.elevator_deg),
            ("throttle", t.throttle, published and published.throttle)]
    if args.json:
        print(json.dumps({"airspeed": t.airspeed, "alpha_deg": rows[0][1],
                          "elevator_deg": rows[1][1], "throttle": t.throttle,
                          "residual": t.residual, "iterations": t.iterations,
                          "published": None if published is None else {
                              "alpha_deg": published.alpha_deg,
                              "elevator_deg": published.elevator_deg,
                              "throttle": published.throttle}}))
        return 0
    print(f"Level-flight trim of the JSBSim MXS2 at {t.airspeed:g} m/s "
          f"(residual {t.residual:.1e}, {t.iterations} Newton iterations)")
    print(f"{'':16}{'JSBSim model':>16}{'published':>16}")
    for name, ours, theirs in rows:
        other = "-" if theirs is None else f"{theirs:.6f}"
        print(f"{name:16}{ours:16.6f}{other:>16}")
    if published is not None:
        print("The published trims were computed with a tail setting of -0.5 deg; the model uses "
              "-0.75 deg, hence the different elevator.")
    return 0


def _start_from(args: argparse.Namespace, fits):
    _number("--airspeed", args.airspeed, 10.0, 25.0, " m/s")
    for option in ("alpha", "pitch"):
        if getattr(args, option) is not None:
            _number(f"--{option}", getattr(args, option), -180.0, 180.0, " deg")
    sim = Simulator()
    if args.trim:
        t = find_trim(sim, args.airspeed)
        alpha, eta, tau = t.alpha, t.elevator, t.throttle
    else:
        try:
            p = fits.published_trim(args.airspeed)
        except FitsError:
            raise UsageError(f"no published trim at {args.airspeed:g} m/s; add --trim for the "
                             "JSBSim model's own trim") from None
        alpha, eta, tau = math.radians(p.alpha_deg), math.radians(p.elevator_deg), p.throttle
    if args.alpha is not None:
        alpha = math.radians(args.alpha)
    pitch = math.radians(args.pitch) if args.pitch is not None else alpha
    v = args.airspeed
    return sim, Start(v * math.cos(alpha), v * math.sin(alpha), pitch, elevator=eta, throttle=tau)


def cmd_replay(args: argparse.Namespace) -> int:
    out = check_output(args.out)
    if Path(args.controls).resolve() == out.resolve():
        raise UsageError(f"--out {out} is the controls file itself; choose another output")
    fits = load_fits()
    sim, start = _start_from(args, fits)
    limit = math.radians(fits.elevator.limit_deg)
    stopped: list[replay.Divergence] = []
    # Read, checked, flown and written one row at a time; the output appears only if all of
    # it could be (an error in row 900,000 leaves no file).
    with trajectory.open_writer(out) as writer:
        for row in replay.fly(sim, start, replay.iter_controls(args.controls, limit), stopped):
            writer.write(row)
    n = writer.rows
    if stopped:
        d = stopped[0]
        print(f"jsbsim-mxs replay: diverged at row {d.row} (t = {d.time:g} s): {d.reason}; "
              f"wrote the {n:,} rows before it to {out}", file=sys.stderr)
        return 1
    print(f"wrote {out}: {n:,} steps, {n * 0.01:.2f} s")
    return 0


MAX_STATES = 10_000  # about 20 ms each: a few minutes at most


def cmd_scenario(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="jsbsim-mxs-scenario-"))
    print(run_scenario(args.name, out))
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    if not 1 <= args.states <= MAX_STATES:
        raise UsageError(f"--states must be in 1..{MAX_STATES:,}, got {args.states}")
    report = fidelity.report(load_fits(), n_states=args.states)
    print(json.dumps(report, indent=2) if args.json else fidelity.format_report(report))
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    result = bench.run(seconds=_number("--seconds", args.seconds, 0.1, 600.0, " s"))
    print(json.dumps(result, indent=None if args.json else 2))
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    formats = parse_formats(args.format)  # checked before the (slow) model load
    out = check_export_folder(args.out)
    files = export_run(Path(args.run), out, formats, best=args.best)
    model = "best_model.zip" if args.best else "model.zip"
    if args.json:
        print(json.dumps({"run": args.run, "model": model, "out": str(out), "sha256": files}))
        return 0
    print(f"exported {args.run}/{model} as {', '.join(formats)} + policy.json, each checked "
          "against SB3")
    print(f"wrote {out}: " + ", ".join(f"{name} ({sha[:12]})" for name, sha in files.items()))


def cmd_manoeuvres(args: argparse.Namespace) -> int:
    if args.json:
        out = []
        for spec in args.spec or api.registered_manoeuvres():
            cls = api.manoeuvre_class(spec)
            out.append({"name": cls.name, "spec": api.manoeuvre_spec(cls), "params": [
                {"name": p.name, "default": p.default, "what": p.what, "doc": p.doc,
                 "settable": p.settable} for p in api.manoeuvre_params(cls).values()]})
        print(json.dumps(out, default=repr))
        return 0
    for spec in args.spec or api.registered_manoeuvres():
        cls = api.manoeuvre_class(spec)
        print(f"{cls.name}  ({api.manoeuvre_spec(cls)})")
        for p in api.manoeuvre_params(cls).values():
            note = "" if p.settable else " (not settable in env or config)"
            doc = f" — {p.doc}" if p.doc else ""
            print(f"  {p.name} = {p.default!r}: {p.what}{doc}{note}")
    return 0


def cmd_pretrained(args: argparse.Namespace) -> int:
    if args.name is None:
        if args.out is not None:
            raise UsageError("--out needs a NAME to fly (jsbsim-mxs pretrained lists them)")
        rows = pretrained.listing()
        if args.json:
            print(json.dumps(rows))
            return 0
        if not rows:
            print(f"no controllers shipped yet in {pretrained.PRETRAINED_DIR}")
            return 0
        print(f"{'name':14}{'manoeuvres':22}{'success':>8}{'terminal':>10}{'size':>9}")
        for r in rows:
            print(f"{r['name']:14}{','.join(r['manoeuvres']):22}{r['success_rate']:8.2f}"
                  f"{r['terminal_reward_mean']:10.3f}{r['bytes'] / 1000:8.1f}k")
        return 0
    if not 1 <= args.episodes <= 1000:
        raise UsageError(f"--episodes must be in 1..1000, got {args.episodes}")
    out = Path(args.out) if args.out is not None else Path("pretrained") / args.name
    result = pretrained.fly_into(args.name, out, episodes=args.episodes)
    if args.json:
        print(json.dumps(result))
        return 0
    for name, r in result["manoeuvres"].items():
        first = r["first_episode"]
        print(f"{name}: success {r['success_rate']:.2f}, terminal reward "
              f"{r['terminal_reward_mean']:.3f} over {r['episodes']} episode(s); first episode "
              f"ended by {first['end_reason']} after {first['steps']} steps")
    print(f"wrote {out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jsbsim-mxs", formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EPILOG,
        description="The FMS MXS2 wind-tunnel model as a JSBSim aircraft, a Gymnasium "
                    "environment for high-alpha manoeuvres and PPO training on it.")

    p.add_argument("--version", action="version", version=f"jsbsim-mxs {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)
    _add_aircraft_commands(sub)
    _add_flight_commands(sub)
    _add_policy_commands(sub)
    add_training_commands(sub)
    add_sweep_command(sub)
    add_results_command(sub, main)
    add_mission_commands(sub)
    return p


def _add_aircraft_commands(sub: Any) -> None:
    """generate, fit-lateral: the aircraft from its data."""
    g = sub.add_parser("generate", help="write the JSBSim aircraft and scenarios from the fits",
                       description="Turn the fits file into aircraft/mxs2/mxs2.xml, its "
                                   "initialisation file and the scenarios in scripts/.")
    g.add_argument("--fits", help="fits file (default: the bundled aircraft/mxs2/mxs2_fits.toml)")
    g.add_argument("--root", help="JSBSim root to write into (default: the package's own)")
    g.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 naming any file that differs from a fresh build")
    g.set_defaults(func=cmd_generate)

    f = sub.add_parser("fit-lateral", help="fit the lateral-directional model to tunnel data",
                       description="Fit side force, rolling and yawing moment (sideslip, alpha, "
                                   "aileron, rudder) to the tunnel's lateral CSV, report the "
                                   "residuals per airspeed, the data range and the couplings "
                                   "not modelled, and estimate the rate derivatives from the "
                                   "geometry. --write puts the result into the fits file's "
                                   "[lateral] table.")
    f.add_argument("--data", help="tunnel CSV (default: ../shared/wind_tunnel/mxs2_lateral.csv "
                                  "beside the repository)")
    f.add_argument("--fits", help="fits file to read and, with --write, update (default: the "
                                  "bundled one)")
    f.add_argument("--out-figures", metavar="DIR",
                   help="draw data-against-fit figures into DIR (e.g. docs/figures/lateral)")
    f.add_argument("--write", action="store_true",
                   help="write the fitted [lateral] table into the fits file")
    f.add_argument("--json", action="store_true", help="print the report as JSON")
    f.set_defaults(func=cmd_fit_lateral)



def _add_flight_commands(sub: Any) -> None:
    """trim, replay, scenario, validate, bench: flying the JSBSim model without a policy."""
    t = sub.add_parser("trim", help="level-flight trim of the JSBSim model",
                       description="Find the alpha, elevator and throttle that hold level flight "
                                   "in the JSBSim model and show the published trim beside it.")
    t.add_argument("--airspeed", type=float, default=15.0, help="m/s, 10..25 (default 15)")
    t.add_argument("--fits", help=argparse.SUPPRESS)
    t.add_argument("--json", action="store_true", help="print JSON")
    t.set_defaults(func=cmd_trim)

    r = sub.add_parser("replay", help="fly a controls CSV and write the states",
                       description="Fly CONTROLS (columns elevator [rad, positive trailing edge "
                                   "up] and throttle [0..1], one row per 0.01 s step) from a "
                                   "start and write the state at the end of each step.")
    r.add_argument("controls", help="CSV with columns elevator (rad, within +-30 deg) and "
                                    "throttle (0..1); others ignored")
    r.add_argument("--out", required=True,
                   help="output CSV (the trajectory columns); a flight that diverges (airspeed "
                        "above 60 m/s, non-finite state) stops there, keeps the rows before it "
                        "and exits with 1")
    r.add_argument("--airspeed", type=float, default=15.0, help="start airspeed, m/s (15)")
    r.add_argument("--trim", action="store_true",
                   help="start from the JSBSim model's true trim instead of the published one")
    r.add_argument("--alpha", type=float, help="start angle of attack, deg (default: trim)")
    r.add_argument("--pitch", type=float, help="start pitch, deg (default: alpha, level)")
    r.set_defaults(func=cmd_replay)

    s = sub.add_parser("scenario", help="fly a stock JSBSim scenario, its CSV into a folder",
                       description="Fly one of the generated JSBSim scenarios (scripts/*.xml) "
                                   "as the stock jsbsim program flies it at 400 Hz and write "
                                   "its CSV into --out (made if missing; default a new "
                                   "temporary folder). Prints the CSV's path.")
    s.add_argument("name", help="scenario: " + ", ".join(scenario_names()))
    s.add_argument("--out", help="folder for the CSV (default: a new temporary folder)")
    s.set_defaults(func=cmd_scenario)

    v = sub.add_parser("validate", help="compare JSBSim with the reference equations",
                       description="Forces and moment at random states over the whole alpha "
                                   "range, and three 2 s manoeuvres flown by both.")
    v.add_argument("--states", type=int, default=300,
                   help=f"random states, 1..{MAX_STATES:,} (300)")
    v.add_argument("--json", action="store_true", help="print JSON")
    v.set_defaults(func=cmd_validate)

    b = sub.add_parser("bench", help="simulator and environment speed (JSON)",
                       description="Measure JSBSim frames/s, environment steps/s, the Python "
                                   "overhead and reset time, in one process and 2 async.")
    b.add_argument("--json", action="store_true", help="one-line JSON")
    b.add_argument("--seconds", type=float, default=3.0,
                   help="time per measurement, 0.1..600 (3)")
    b.set_defaults(func=cmd_bench)



def _add_policy_commands(sub: Any) -> None:
    """export, manoeuvres, pretrained: a trained controller out, the manoeuvres' parameters,
    the shipped controllers."""
    x = sub.add_parser("export", help="export a run's controller: ONNX, numpy, C",
                       description="Write the trained run's deterministic actor as policy.onnx, "
                                   "policy.npz and C99 (mxs_policy.h/.c, with the on-board "
                                   "elevator loop), and policy.json describing the observation, "
                                   "action, control period, network and provenance. Fly it "
                                   "with `jsbsim-mxs evaluate RUN --policy DIR` or "
                                   "jsbsim_mxs.policy.load_policy.")
    x.add_argument("run", help="a trained run folder (runs/NAME)")
    x.add_argument("--out", required=True, help="output folder (must not exist or be empty)")
    x.add_argument("--best", action="store_true",
                   help="export best_model.zip (the best of the evaluations during training, "
                        "the controller of recipes that keep it) instead of model.zip")
    x.add_argument("--format", default="onnx,npz,c",
                   help="comma-separated subset of onnx,npz,c (default all; policy.json always)")
    x.add_argument("--json", action="store_true", help="print the files and their sha256 as JSON")
    x.set_defaults(func=cmd_export)

    m = sub.add_parser("manoeuvres", help="list manoeuvres and their parameters",
                       description="The registered manoeuvres (or those named) with each "
                                   "parameter's default, type and bounds.")
    m.add_argument("spec", nargs="*",
                   help="names, package.module:Class or file.py:Class (default: all registered)")
    m.add_argument("--json", action="store_true", help="print JSON")
    m.set_defaults(func=cmd_manoeuvres)

    pt = sub.add_parser("pretrained", help="list or fly the shipped controllers",
                        description="Without NAME: the shipped controllers (name, manoeuvres, "
                                    "success, terminal reward, size). With NAME: fly it from "
                                    "the published start (seed 0, and on) with the numpy "
                                    "runtime, no torch, and write <manoeuvre>_output.csv, "
                                    "figures and summary.json into --out.")
    pt.add_argument("name", nargs="?", help="a shipped controller (see the list)")
    pt.add_argument("--out", metavar="DIR",
                    help="output folder, new or empty (default pretrained/NAME)")
    pt.add_argument("--episodes", type=int, default=1, help="episodes per manoeuvre, 1..1000 (1)")
    pt.add_argument("--json", action="store_true", help="print JSON")
    pt.set_defaults(func=cmd_pretrained)


def _empty_values(parser: argparse.ArgumentParser, args: argparse.Namespace) -> str | None:
    """The first option given an empty string: `--out ''` would otherwise mean the default (or
    the working folder) without a word."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for action in sub.choices[args.command]._actions:
        value = getattr(args, action.dest, None)
        values = value if isinstance(value, list) else [value]
        if any(isinstance(v, str) and not v.strip() for v in values):
            return action.option_strings[-1] if action.option_strings else action.dest
    return None


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    empty = _empty_values(parser, args)
    if empty is not None:
        print(f"jsbsim-mxs {args.command}: error: {empty} is empty; give a value",
              file=sys.stderr)
        return 2
    # The command line as typed, for the run folder's record.
    args.argv = ["jsbsim-mxs", *argv] if argv is not None else list(sys.argv)

    expected: tuple[type[BaseException], ...] = (
        FitsError, ReplayError, SimulationError, TrajectoryError, TrimError, UsageError,
        ConfigError, RunError, OutputError, ExportError, PolicyError, ManoeuvreError,
        SweepError, PretrainedError, ScenarioError)
    try:
        return int(args.func(args) or 0)
    except expected as exc:
        message = " ".join(str(exc).splitlines())  # one line, whatever the exception held
        print(f"jsbsim-mxs {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    # `python -m jsbsim_mxs.cli`: run the imported module's main, so the error classes the
    # subcommand modules raise (jsbsim_mxs.cli.UsageError) are the ones it catches.
    from jsbsim_mxs.cli import main as _main

    sys.exit(_main())
