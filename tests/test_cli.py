"""The aircraft-side commands: replay, trim, validate, generate, and the stock jsbsim scenarios."""

from __future__ import annotations

import csv
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.cli import main
from jsbsim_mxs.flight import fidelity, trajectory
from jsbsim_mxs.paths import jsbsim_root

REPO = jsbsim_root()


def _controls(path: Path, rows: list[tuple[object, object]], extra: bool = True) -> Path:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time", "elevator", "throttle", "note"] if extra else ["elevator", "throttle"])
        for i, (e, t) in enumerate(rows):
            w.writerow([i * 0.01, e, t, "x"] if extra else [e, t])
    return path


def test_replay_writes_one_row_per_step(tmp_path: Path) -> None:
    trim = load_fits().published_trim(15.0)
    eta = math.radians(trim.elevator_deg)
    rows = [(eta + (0.05 if 20 <= i < 40 else 0.0), trim.throttle) for i in range(100)]
    src = _controls(tmp_path / "c.csv", rows)
    out = tmp_path / "s.csv"
    assert main(["replay", str(src), "--out", str(out)]) == 0
    header = out.read_text().splitlines()[0]
    assert header == ",".join(trajectory.COLUMNS)
    traj = trajectory.read_csv(out)
    assert len(traj["time"]) == 100
    assert traj["time"][0] == pytest.approx(0.01) and traj["time"][-1] == pytest.approx(1.0)
    np.testing.assert_array_equal(traj["elevator"], [r[0] for r in rows])
    assert 13.0 < traj["x"][-1] < 16.0  # about a second at 15 m/s
    # The doublet pitches the aircraft up and back.
    pitch = trajectory.pitch_from_quaternion(traj["qy"], traj["qw"])
    assert pitch.max() > math.radians(5.0)


def test_replay_from_true_trim_holds_level_flight(tmp_path: Path) -> None:
    src = _controls(tmp_path / "c.csv", [(0.0, 0.0)] * 5, extra=False)
    out = tmp_path / "s.csv"
    # Controls are replaced below by the trim's own, so the flight must stay level.
    from jsbsim_mxs.flight.sim import Simulator
    from jsbsim_mxs.flight.trim import find_trim

    t = find_trim(Simulator(), 17.5)
    src = _controls(tmp_path / "c.csv", [(t.elevator, t.throttle)] * 200, extra=False)
    assert main(["replay", str(src), "--out", str(out), "--airspeed", "17.5", "--trim"]) == 0
    traj = trajectory.read_csv(out)
    assert abs(traj["z"][-1]) < 1e-3 and traj["x"][-1] == pytest.approx(35.0, abs=0.05)


@pytest.mark.parametrize(("content", "words"), [
    ("", ["empty"]),
    ("elevator,other\n0.1,2\n", ["missing column", "throttle"]),
    ("elevator,throttle\n", ["no data rows"]),
    ("elevator,throttle\n0.0,0.5\n0.1,abc\n", ["row 2", "'throttle'", "abc"]),
    ("elevator,throttle\nnan,0.5\n", ["row 1", "'elevator'", "not finite"]),
    ("elevator,throttle\n0.0,0.5\n0.0,1.5\n", ["row 2", "throttle", "outside 0..1"]),
])
def test_replay_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture, content: str,
                          words: list[str]) -> None:
    src = tmp_path / "bad.csv"
    src.write_text(content)
    out = tmp_path / "s.csv"
    assert main(["replay", str(src), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "bad.csv" in err and "Traceback" not in err and err.count("\n") == 1
    for w in words:
        assert w in err
    assert not out.exists()


def test_replay_missing_file_and_unknown_published_trim(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture) -> None:
    assert main(["replay", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o.csv")]) == 2
    assert "nope.csv" in capsys.readouterr().err
    src = _controls(tmp_path / "c.csv", [(0.0, 0.5)] * 3)
    assert main(["replay", str(src), "--out", str(tmp_path / "o.csv"), "--airspeed", "12"]) == 2
    assert "--trim" in capsys.readouterr().err
    assert not (tmp_path / "o.csv").exists()


def test_trim_command_prints_both_trims(capsys: pytest.CaptureFixture) -> None:
    assert main(["trim", "--airspeed", "15", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["residual"] < 1e-6
    assert r["alpha_deg"] == pytest.approx(2.0575, abs=0.01)
    assert r["published"]["elevator_deg"] == pytest.approx(-3.8954256604237965)
    assert main(["trim", "--airspeed", "30"]) == 2
    assert "10..25" in capsys.readouterr().err


def test_validate_reports_agreement(capsys: pytest.CaptureFixture,
                                    monkeypatch: pytest.MonkeyPatch) -> None:
    # The command's wiring and report: its manoeuvres cut to their first 0.3 s here, as the
    # reference's RK4 in Python takes about 40 s each for the full 2 s (tests/test_fidelity.py
    # checks those).
    control_sequences = fidelity.control_sequences
    monkeypatch.setattr(fidelity, "control_sequences", lambda fits: control_sequences(fits, 30))
    assert main(["validate", "--states", "50", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert all(v < 0.01 for v in r["forces_max_error_fraction"].values())
    assert set(r["trajectories_2s"]) == {"doublet", "pullup", "pushover"}
    for a in r["trajectories_2s"].values():
        assert a["position_cm"] < 5.0 and a["pitch_deg"] < 0.5


def test_generate_check_names_a_stale_file(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    root = tmp_path / "root"
    assert main(["generate", "--root", str(root)]) == 0
    assert main(["generate", "--check", "--root", str(root)]) == 0
    script = root / "scripts" / "mxs2_level.xml"
    script.write_text(script.read_text() + "\n")
    capsys.readouterr()
    assert main(["generate", "--check", "--root", str(root)]) == 1
    assert "mxs2_level.xml" in capsys.readouterr().err


def test_generate_removes_the_longitudinal_build_of_an_earlier_6dof_aircraft(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    """A longitudinal-only fits file leaves no mxs2_longitudinal.xml behind: MXS-v0 would fly it."""
    from jsbsim_mxs.aero import lateral_fit
    from jsbsim_mxs.aero.fits import default_fits_path

    root = tmp_path / "root"
    build = root / "aircraft" / "mxs2" / "mxs2_longitudinal.xml"
    assert main(["generate", "--root", str(root)]) == 0 and build.is_file()
    text = default_fits_path().read_text(encoding="utf-8")
    start, end = text.index(lateral_fit.BEGIN), text.index(lateral_fit.END)
    lon = tmp_path / "lon.toml"
    lon.write_text(text[:start] + text[end + len(lateral_fit.END) + 1:], encoding="utf-8")
    capsys.readouterr()
    assert main(["generate", "--check", "--fits", str(lon), "--root", str(root)]) == 1
    assert f"obsolete: {build}" in capsys.readouterr().err
    assert main(["generate", "--fits", str(lon), "--root", str(root)]) == 0
    assert f"removed   {build}" in capsys.readouterr().out and not build.exists()
    assert main(["generate", "--check", "--fits", str(lon), "--root", str(root)]) == 0


@pytest.mark.parametrize("name", ["mxs2_level", "mxs2_doublet", "mxs2_pullup"])
def test_stock_jsbsim_runs_the_scenarios(tmp_path: Path, name: str) -> None:
    exe = shutil.which("jsbsim") or str(Path(sys.executable).parent / "jsbsim")
    if not Path(exe).exists():
        pytest.fail("the jsbsim console script (from the jsbsim wheel) is not installed")
    script = REPO / "scripts" / f"{name}.xml"
    proc = subprocess.run([exe, f"--root={REPO}", f"--script={script}",
                           "--simulation-rate=400", f"--outputpath={tmp_path}"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = list(csv.reader((tmp_path / f"{name}.csv").open()))
    data = np.array(rows[1:], dtype=float)
    end = {"mxs2_level": 10.0, "mxs2_doublet": 6.0, "mxs2_pullup": 3.0}[name]
    assert len(rows[0]) == 11 and data[-1, 0] == pytest.approx(end, abs=0.011)
    assert len(data) >= int(end * 100) and np.isfinite(data).all()
    if name == "mxs2_level":
        # Stock JSBSim with the script's settings flies exactly what the Python wrapper flies.
        from jsbsim_mxs.flight import fidelity
        from jsbsim_mxs.flight.sim import Simulator

        fits = load_fits()
        trim = fits.published_trim(15.0)
        controls = np.tile([math.radians(trim.elevator_deg), trim.throttle], (1000, 1))
        ours = fidelity.jsbsim_trajectory(Simulator(), fits, controls)[-1]
        x, z = data[-1, 1] * 0.3048, (data[0, 2] - data[-1, 2]) * 0.3048
        assert abs(x - ours[0]) < 1e-3 and abs(z - ours[1]) < 1e-3
    if name == "mxs2_pullup":  # full up elevator and throttle reach the vertical
        assert np.abs(data[:, 6]).max() > math.radians(60.0)


def test_stock_jsbsim_runs_the_gust_and_turbulence_scenario(tmp_path: Path) -> None:
    exe = shutil.which("jsbsim") or str(Path(sys.executable).parent / "jsbsim")
    name = "mxs2_gust_turbulence"
    proc = subprocess.run([exe, f"--root={REPO}", f"--script={REPO / 'scripts' / f'{name}.xml'}",
                           "--simulation-rate=400", f"--outputpath={tmp_path}"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr[-2000:]
    rows = list(csv.reader((tmp_path / f"{name}.csv").open()))
    data = np.array(rows[1:], dtype=float)
    assert rows[0][-1].endswith("atmosphere/total-wind-down-fps") and np.isfinite(data).all()
    t, north, down = data[:, 0], data[:, -2] * 0.3048, data[:, -1] * 0.3048
    assert data[0, 2] * 0.3048 == pytest.approx(30.0, abs=1e-6)  # flown at the turbulence height
    assert np.std(north[t < 2.0]) > 0.05  # turbulence from the start
    # the 2 m/s updraft (negative down): at full strength over 2.5..3.0 s, over the turbulence
    gust = down[(t >= 2.5) & (t <= 3.0)].mean() - down[t < 2.0].mean()
    assert -3.0 < gust < -1.0


def test_scenario_writes_its_csv_into_the_named_folder_only(
        tmp_path: Path, capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "made" / "here"
    assert main(["scenario", "mxs2_pullup", "--out", str(out)]) == 0
    csv_path = Path(capsys.readouterr().out.strip().splitlines()[-1])
    assert csv_path == out / "mxs2_pullup.csv" and csv_path.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["made"]  # nothing in the working folder
    assert not list(REPO.glob("*.csv"))  # nor in the repository root
    rows = list(csv.reader(csv_path.open()))
    assert float(rows[-1][0]) == pytest.approx(3.0, abs=0.011)  # the pull-up's 3 s
    exe = shutil.which("jsbsim") or str(Path(sys.executable).parent / "jsbsim")
    stock = tmp_path / "stock"
    stock.mkdir()  # the console writes nothing into a folder that does not exist
    subprocess.run([exe, f"--root={jsbsim_root()}", f"--script={REPO}/scripts/mxs2_pullup.xml",
                    "--simulation-rate=400", f"--outputpath={stock}"], check=True,
                   capture_output=True, timeout=120)
    assert (stock / "mxs2_pullup.csv").read_bytes() == csv_path.read_bytes()  # the same flight
    assert main(["scenario", "mxs2_nope", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "mxs2_level" in err and "Traceback" not in err
    assert main(["scenario", "mxs2_pullup", "--out", str(csv_path)]) == 2
    assert "is not a folder" in capsys.readouterr().err


def test_a_broken_lazy_manoeuvre_does_not_break_the_command_line(
        capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch) -> None:
    # --help lines name the manoeuvres that take each env key; a registration whose class does
    # not load must not make every later command fail while the parser is built.
    from jsbsim_mxs import manoeuvres

    monkeypatch.setattr(manoeuvres, "_REGISTRY", dict(manoeuvres._REGISTRY))
    manoeuvres.register_manoeuvre("broken_lazy", "no_such_module_here:Nothing")
    assert main(["manoeuvres", "descent"]) == 0
    assert "x_lim" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main(["train", "--help"])
    assert exc.value.code == 0 and "env.x_lim" in capsys.readouterr().out


def test_every_scalar_env_option_has_a_train_flag_that_reaches_the_config(
        capsys: pytest.CaptureFixture) -> None:
    # The flags come from the option declarations: a new option of one number, switch or word
    # has one; the hand-written flags keep their names.
    from jsbsim_mxs.cli import build_parser
    from jsbsim_mxs.envs.options import OPTIONS
    from jsbsim_mxs.train_cli import OVERRIDES, config_from_args

    scalar = [o.name for o in OPTIONS if o.config and not isinstance(o.default, dict | tuple)]
    assert "latency" in scalar and "sensor_noise" in scalar and "air_data" in scalar
    assert all(OVERRIDES[n] == f"env.{n}" for n in scalar)
    for kept in ("steps", "seed", "n_envs", "eval_every", "depth", "width", "x_lim", "w_wp",
                 "airspeed_noise", "alpha_noise", "gamma_noise"):
        assert kept in OVERRIDES, kept
    parse = build_parser().parse_args
    cfg = config_from_args(parse([
        "train", "--preset", "E", "--airspeed", "18", "--air-data", "--latency", "2",
        "--start", "trim", "--sensor-noise", "0.5", "--no-reduced-observation",
        "--max-steps", "500", "--x-lim", "40", "--alpha-noise", "0.1"]))
    assert {k: cfg.env[k] for k in ("airspeed", "air_data", "latency", "start", "sensor_noise",
                                    "reduced_observation", "max_steps", "x_lim",
                                    "alpha_noise")} == {
        "airspeed": 18.0, "air_data": True, "latency": 2, "start": "trim", "sensor_noise": 0.5,
        "reduced_observation": False, "max_steps": 500, "x_lim": 40.0, "alpha_noise": 0.1}
    assert "env.latency = 2" in cfg.description
    untouched = config_from_args(parse(["train", "--preset", "E"]))
    assert untouched == config_from_args(parse(["train"]))
    # A value the declaration refuses is one line naming the key; --resume refuses the flags.
    assert main(["train", "--latency", "11", "--out", "/nonexistent/run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "latency" in err and "Traceback" not in err
    assert main(["train", "--resume", "/nonexistent/run", "--air-data"]) == 2
    assert "--air-data cannot be given with it" in capsys.readouterr().err


def test_tools_end_on_ctrl_c_without_a_traceback(capsys: pytest.CaptureFixture) -> None:
    from jsbsim_mxs.usage import run_tool

    def interrupted() -> None:
        raise KeyboardInterrupt

    assert run_tool(interrupted) == 130
    assert capsys.readouterr().err == "interrupted\n"
    assert run_tool(lambda: 3) == 3 and run_tool(lambda: None) == 0
