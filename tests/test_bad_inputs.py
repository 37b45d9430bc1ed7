"""Bad inputs found by trying the package as a new user would: each is a one-line error, exit
code 2, no traceback, and nothing on disk lost or half-written."""

from __future__ import annotations

import contextlib
import os
import re
import signal
from collections.abc import Iterator
from pathlib import Path

import pytest

from jsbsim_mxs.cli import main
from jsbsim_mxs.files import InputError, input_lines, read_input, read_input_text


@contextlib.contextmanager
def deadline(seconds: float) -> Iterator[None]:
    """Fail instead of hanging: SIGALRM interrupts even a blocking open() of a FIFO."""

    def hang(*_: object) -> None:
        raise TimeoutError(f"still running after {seconds} s (a hang)")

    old = signal.signal(signal.SIGALRM, hang)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def one_line_error(capsys: pytest.CaptureFixture, argv: list[str], seconds: float = 30) -> str:
    with deadline(seconds):
        code = main(argv)
    err = capsys.readouterr().err
    # fit-lateral's progress lines are not errors
    lines = [line for line in err.splitlines() if line.strip() and
             not line.startswith("  iteration ")]
    assert code == 2, (argv, code, err)
    assert "Traceback" not in err
    assert len(lines) == 1 and lines[0].startswith("jsbsim-mxs "), err
    return lines[0]


@pytest.fixture
def fifo(tmp_path: Path) -> Path:
    path = tmp_path / "pipe.csv"
    os.mkfifo(path)
    return path


# --- the shared input opener -------------------------------------------------------------------
def test_input_opener_refuses_what_is_not_a_regular_file(tmp_path: Path, fifo: Path) -> None:
    with deadline(5):
        for path, why in ((fifo, "not a regular file"), (tmp_path, "is a folder"),
                          (tmp_path / "nope", "No such file"), (Path("/dev/zero"),
                                                                 "not a regular file")):
            with pytest.raises(InputError, match=why):
                read_input(path)
    with pytest.raises(InputError, match="empty file name"):
        read_input("")


def test_input_text_names_the_line_of_a_bad_byte(tmp_path: Path) -> None:
    path = tmp_path / "latin1.csv"
    path.write_bytes(b"\xef\xbb\xbfa,b\n1,2\nK\xf6ln,3\n")  # a BOM, then Latin-1 on line 3
    with pytest.raises(InputError, match=r"line 3: not UTF-8 .*0xf6"):
        read_input_text(path)
    with pytest.raises(InputError, match=r"line 3: not UTF-8"):
        list(input_lines(path))
    path.write_bytes("\ufeffa,b\n1,2\n".encode())
    assert read_input_text(path) == "a,b\n1,2\n"
    assert list(input_lines(path)) == ["a,b\n", "1,2\n"]


@pytest.mark.parametrize("argv", [
    ["generate", "--check", "--fits", "{fifo}"],
    ["trim", "--fits", "{fifo}"],
    ["replay", "{fifo}", "--out", "{tmp}/out.csv"],
    ["fit-lateral", "--data", "{fifo}"],
    ["fit-lateral", "--fits", "{fifo}"],
    ["train", "--config", "{fifo}"],
    ["train", "--waypoints", "{fifo}"],
    ["robustness", "{tmp}/no-run", "--levels", "{fifo}"],
    ["sweep", "{fifo}"],
    ["manoeuvres", "{fifo}:Perch"],
], ids=lambda a: " ".join(a[:2]))
def test_a_fifo_as_input_is_refused_not_waited_on(argv: list[str], fifo: Path, tmp_path: Path,
                                                  capsys: pytest.CaptureFixture) -> None:
    if argv[0] == "manoeuvres":
        fifo = fifo.rename(fifo.with_suffix(".py"))
    line = one_line_error(capsys, [a.format(fifo=fifo, tmp=tmp_path) for a in argv], 20)
    assert "not a regular file" in line and fifo.name in line


# --- data loss and corrupt output ----------------------------------------------------------------
BUNDLED = Path(__file__).resolve().parents[1] / "aircraft" / "mxs2" / "mxs2_fits.toml"


def _fits_with(tmp_path: Path, key: str, value: str) -> Path:
    lines = BUNDLED.read_text(encoding="utf-8").splitlines()
    hits = [i for i, line in enumerate(lines) if line.split("=")[0].strip() == key]
    assert hits, key
    lines[hits[0]] = f"{key} = {value}"
    path = tmp_path / "fits.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize("key, value, why", [
    ("cla", "-1e200", "within -1000..1000"),
    ("cd0", "1e300", "within -1000..1000"),
    ("poly", "[1e300, -0.48042, -0.011822, 13.490, 0.46518, -4.1090]", r"thrust.poly\[0\]"),
    ("flat_plate_cd", "-1.8", "must be >= 0"),
    ("cla", "-5.0", "lift slope"),
])
def test_fits_that_make_no_physical_sense_write_nothing(tmp_path: Path, key: str, value: str,
                                                        why: str,
                                                        capsys: pytest.CaptureFixture) -> None:
    fits = _fits_with(tmp_path, key, value)
    root = tmp_path / "root"
    line = one_line_error(capsys, ["generate", "--fits", str(fits), "--root", str(root)])
    assert re.search(why, line), line
    assert not root.exists()


def test_generated_xml_must_be_finite() -> None:
    from jsbsim_mxs.cli import UsageError, _check_finite

    good = b"<fdm_config><table><tableData>1 2\n3 4</tableData></table></fdm_config>"
    _check_finite({Path("a.xml"): good})
    for bad in (b"nan", b"-inf", b"inf"):
        xml = b"<fdm_config><!-- nan in a comment is text --><v>1 " + bad + b"</v></fdm_config>"
        with pytest.raises(UsageError, match=r"a\.xml: <v> \(line 1\) would hold"):
            _check_finite({Path("a.xml"): xml})


def _sweep_file(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text('presets = ["E"]\nseeds = 1\n[set]\n"train.timesteps" = 2048\n')
    return path


def test_sweep_refuses_a_folder_that_is_not_a_sweep(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "summary.md").write_text("my notes")
    (mine / "trials.csv").write_text("my table")
    line = one_line_error(capsys, ["sweep", str(_sweep_file(tmp_path)), "--out", str(mine)])
    assert "not a sweep folder" in line
    assert (mine / "summary.md").read_text() == "my notes"
    assert sorted(p.name for p in mine.iterdir()) == ["summary.md", "trials.csv"]


@pytest.mark.parametrize("kind", ["file", "under a file", "/proc", "empty"])
def test_output_folders_that_cannot_be_made(kind: str, tmp_path: Path,
                                            capsys: pytest.CaptureFixture) -> None:
    afile = tmp_path / "afile"
    afile.write_text("keep")
    out = {"file": str(afile), "under a file": str(afile / "x"), "/proc": "/proc/jsbsim-mxs/x",
           "empty": ""}[kind]
    sweep = str(_sweep_file(tmp_path))
    for argv in (["sweep", sweep, "--out", out], ["export", str(tmp_path / "run"), "--out", out],
                 ["fit-lateral", "--data", str(afile), "--out-figures", out],
                 ["train", "--out", out, "--steps", "64", "--no-progress"]):
        one_line_error(capsys, argv)
    assert afile.read_text() == "keep"


# --- trainer keywords: ranges checked before the run folder exists -------------------------------
@pytest.mark.parametrize("sets, why", [
    (["ppo.learning_rate=1e9"], r"ppo.learning_rate must be a number in \(0, 1\]"),
    (["ppo.target_kl=-1"], "ppo.target_kl must be a number > 0"),
    (["ppo.batch_size=1_000_000_000"], "larger than a rollout"),
    (["train.algo='SAC'", "sac.gamma=2"], "sac.gamma"),
    (["train.algo='SAC'", "sac.tau=5"], "sac.tau"),
    (["train.algo='SAC'", "sac.buffer_size=-1"], "sac.buffer_size"),
    (["train.algo='SAC'", "sac.batch_size=0"], "sac.batch_size"),
    (["train.algo='SAC'", "sac.train_freq=0"], "sac.train_freq"),
])
def test_trainer_keywords_out_of_range(sets: list[str], why: str, tmp_path: Path,
                                       capsys: pytest.CaptureFixture) -> None:
    out = tmp_path / "run"
    argv = ["train", "--out", str(out), "--no-progress"]
    for item in sets:
        argv += ["--set", item]
    assert re.search(why, one_line_error(capsys, argv))
    assert not out.exists()


# --- fit-lateral on data that cannot determine a fit ---------------------------------------------
def _tunnel(tmp_path: Path, name: str, rows: list[list[str]], header: list[str]) -> Path:
    import csv

    path = tmp_path / name
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows([header, *rows])
    return path


@pytest.fixture(scope="module")
def tunnel_rows() -> tuple[list[str], list[list[str]]]:
    import csv

    from jsbsim_mxs.aero.lateral_fit import default_data_path

    path = default_data_path()
    if not path.is_file():
        pytest.skip(f"no shared tunnel data at {path}")
    rows = list(csv.reader(path.open(newline="")))
    return rows[0], rows[1:]


def test_fit_lateral_refuses_degenerate_data(tmp_path: Path, tunnel_rows,
                                             capsys: pytest.CaptureFixture) -> None:
    header, rows = tunnel_rows
    lateral = next(r for r in rows if r[0] == "2022-04-05")
    alpha = next(r for r in rows if r[0] == "2021-11-18")
    fits = tmp_path / "fits.toml"
    fits.write_bytes(BUNDLED.read_bytes())
    before = fits.read_bytes()
    two = _tunnel(tmp_path, "two.csv", [lateral, alpha], header)
    assert "no scatter" in one_line_error(capsys, ["fit-lateral", "--data", str(two),
                                                   "--fits", str(fits), "--write"])
    repeated = _tunnel(tmp_path, "repeated.csv", [lateral] * 30 + [alpha] * 30, header)
    line = one_line_error(capsys, ["fit-lateral", "--data", str(repeated), "--fits", str(fits),
                                   "--write"])
    assert "do not determine" in line
    loads = [i for i, c in enumerate(header) if c.startswith("load_")]
    zero = [[("0" if i in loads else v) for i, v in enumerate(r)] for r in rows]
    assert "no scatter" in one_line_error(capsys, ["fit-lateral", "--data",
                                                   str(_tunnel(tmp_path, "zero.csv", zero,
                                                               header))])
    twice = _tunnel(tmp_path, "twice.csv", [[*r, "0"] for r in rows[:50]],
                    [*header, "rudder_deg"])
    assert "appears twice" in one_line_error(capsys, ["fit-lateral", "--data", str(twice)])
    big = [r[:] for r in rows[:20]]
    big[5][0] = "x" * 200_000
    assert "not readable as CSV" in one_line_error(
        capsys, ["fit-lateral", "--data", str(_tunnel(tmp_path, "big.csv", big, header))])
    assert fits.read_bytes() == before


def test_fit_lateral_write_replaces_a_hand_written_table(tmp_path: Path) -> None:
    from jsbsim_mxs.aero import lateral_fit

    text = BUNDLED.read_text(encoding="utf-8")
    bare = "\n".join(line for line in text.splitlines() if not line.startswith("# --- ")) + "\n"
    out = lateral_fit.replace_section(bare, "[lateral]\nspan_m = 1.0\n")
    assert out.count("[lateral]") == 1 and "[[trim]]" in out
    assert out.index("[lateral]") < out.index("# Published trim points") < out.index("[[trim]]")
    broken = text.replace(lateral_fit.END, "")
    with pytest.raises(lateral_fit.LateralDataError, match="restore that line"):
        lateral_fit.replace_section(broken, "[lateral]\n")


# --- a run killed before its first checkpoint -----------------------------------------------------
def test_a_run_killed_before_its_first_checkpoint_restarts(tmp_path: Path) -> None:
    import json
    import shutil
    import subprocess
    import sys
    import time

    run = tmp_path / "E"
    argv = ["train", "--preset", "E", "--steps", "1024", "--set", "ppo.n_steps=512",
            "--checkpoint-every", "1000000", "--eval-every", "0", "--no-eval", "--no-progress",
            "--out", str(run)]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])}
    proc = subprocess.Popen([sys.executable, "-m", "jsbsim_mxs.cli", *argv], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline_at = time.monotonic() + 120
        while not (run / "monitor").is_dir() and proc.poll() is None:
            assert time.monotonic() < deadline_at, "training never started"
            time.sleep(0.05)
    finally:
        proc.kill()  # kill -9, before the first checkpoint
        proc.wait()
    assert not (run / "checkpoints").is_dir() or not any((run / "checkpoints").iterdir())
    other = tmp_path / "E2"
    shutil.copytree(run, other)
    assert main(argv) == 0  # the same command again starts it over
    assert json.loads((run / "metadata.json").read_text())["status"] == "finished"
    assert (run / "model.zip").is_file()
    assert main(["train", "--resume", str(other), "--no-progress", "--no-eval"]) == 0
    meta = json.loads((other / "metadata.json").read_text())
    assert meta["status"] == "finished" and meta["timesteps_done"] == 1024


def test_messages_about_a_trained_run(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    import json

    run = tmp_path / "E"
    assert main(["train", "--preset", "E", "--steps", "1024", "--set", "ppo.n_steps=512",
                 "--eval-every", "0", "--no-eval", "--no-progress", "--out", str(run)]) == 0
    out = capsys.readouterr().out
    assert out.strip().endswith("model.zip, config.toml, metadata.json")  # --no-eval: no eval/
    line = one_line_error(capsys, ["link", str(run), "--sequence", "climb"])
    assert "trained on several manoeuvres" in line and "flies only climb" in line
    line = one_line_error(capsys, ["evaluate", str(run), "--alpha-noise", "100"])
    assert "the evaluation options" in line and "alpha_noise" in line
    # config.toml's total edited below the steps a checkpoint has: refused, not "finished".
    meta = json.loads((run / "metadata.json").read_text())
    (run / "metadata.json").write_text(json.dumps({**meta, "status": "interrupted"}))
    (run / "model.zip").unlink()
    config = (run / "config.toml").read_text().replace("timesteps = 1024", "timesteps = 512")
    (run / "config.toml").write_text(config)
    line = one_line_error(capsys, ["train", "--resume", str(run)])
    assert "train.timesteps 512 is below the 1,024 steps" in line


def test_fit_lateral_reads_a_byte_order_mark(tmp_path: Path, tunnel_rows) -> None:
    from jsbsim_mxs.aero.lateral_fit import read_tunnel

    header, rows = tunnel_rows
    some = rows[:50] + rows[-50:]  # both sessions
    path = _tunnel(tmp_path, "bom.csv", some, header)
    path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    assert len(read_tunnel(path)) == len(read_tunnel(_tunnel(tmp_path, "plain.csv", some,
                                                             header))) == 100


# --- values accepted silently before ------------------------------------------------------------
@pytest.mark.parametrize("argv, why", [
    (["robustness", "{tmp}/run", "--seed", str(2**64)], "--seed must be in 0..4,294,967,246"),
    (["evaluate", "{tmp}/run", "--seed", str(2**32 - 1), "--episodes", "2"], "--seed must be"),
    (["link", "{tmp}/run", "--seed", "-1"], "--seed must be"),
    (["train", "--steps", str(10**20), "--out", "{tmp}/run"], "train.timesteps"),
    (["train", "--resume", "{tmp}/run", "--steps", str(10**20)], "no such run folder"),
    (["train", "--out", ""], "--out is empty"),
    (["replay", "{tmp}/c.csv", "--out", ""], "--out is empty"),
    (["generate", "--root", ""], "--root is empty"),
    (["fit-lateral", "--fits", ""], "--fits is empty"),
])
def test_values_out_of_range(argv: list[str], why: str, tmp_path: Path,
                             capsys: pytest.CaptureFixture) -> None:
    line = one_line_error(capsys, [a.format(tmp=tmp_path) for a in argv])
    assert why in line, line
    assert not (tmp_path / "run").exists()


def test_replay_refuses_rows_longer_than_the_header(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture) -> None:
    controls = tmp_path / "c.csv"
    controls.write_text("elevator,throttle\n0,0.2\n0,0.2,0.3\n")
    line = one_line_error(capsys, ["replay", str(controls), "--out", str(tmp_path / "o.csv")])
    assert "row 2 has 3 cells, the header 2" in line
    assert not (tmp_path / "o.csv").exists()
    controls.write_text("elevator,throttle\n0.5236,0.2\n")  # just beyond 30 deg
    line = one_line_error(capsys, ["replay", str(controls), "--out", str(tmp_path / "o.csv")])
    assert ("0.5236 rad is outside the model's ±0.5236 rad (±30°, exactly "
            "±0.5235987755982988)") in line


def test_user_manoeuvres_that_return_nonsense() -> None:
    from dataclasses import dataclass

    from jsbsim_mxs.manoeuvres import Manoeuvre, ManoeuvreError, Outcome, register_manoeuvre

    with pytest.raises(ManoeuvreError, match="reward must be a finite number, got nan"):
        Outcome(float("nan"), False, None, {})
    with pytest.raises(ManoeuvreError, match="terminated must be True or False, got 'no'"):
        Outcome(0.0, "no", None, {})  # type: ignore[arg-type]
    with pytest.raises(ManoeuvreError, match=r"not a jsbsim_mxs\.Manoeuvre subclass"):
        register_manoeuvre("x", 123)  # type: ignore[arg-type]

    @dataclass
    class Lazy(Manoeuvre):
        name = "lazy_fuzz"

        def step(self, s: object) -> Outcome:
            return None  # type: ignore[return-value]

    @dataclass
    class Nan(Manoeuvre):
        name = "nan_fuzz"

        def step(self, s: object) -> Outcome:
            return Outcome(float("nan"), False, None, {})

    with pytest.raises(ManoeuvreError, match="'lazy_fuzz': step returned None, not an Outcome"):
        Lazy().step(None)
    with pytest.raises(ManoeuvreError, match=r"'nan_fuzz': step: Outcome\.reward"):
        Nan().step(None)
    assert Lazy.step.__name__ == "step"


def _fake_run(folder: Path, manoeuvre: str = "climb") -> Path:
    import json

    from jsbsim_mxs.training import runs
    from jsbsim_mxs.training.config import load_preset

    folder.mkdir()
    (folder / "config.toml").write_text(load_preset("E").to_toml())
    (folder / "metadata.json").write_text(json.dumps({
        "format": runs.FORMAT, "format_version": 1, "status": "finished",
        "timesteps_done": 2048, "manoeuvres": {manoeuvre: {"spec": manoeuvre}}}))
    return folder


def test_a_config_edited_to_another_manoeuvre_is_refused(tmp_path: Path) -> None:
    from jsbsim_mxs.training import runs

    ok = _fake_run(tmp_path / "ok")
    runs.check_trained_manoeuvres(ok, runs.load_config(ok))
    edited = _fake_run(tmp_path / "edited", "hover")
    with pytest.raises(runs.RunError, match="flies climb, but the run was trained on hover"):
        runs.check_trained_manoeuvres(edited, runs.load_config(edited))


def test_damaged_run_files_say_what_is_wrong(tmp_path: Path,
                                             capsys: pytest.CaptureFixture) -> None:
    import json

    from jsbsim_mxs.training import runs

    run = _fake_run(tmp_path / "run")
    meta = json.loads((run / "metadata.json").read_text())
    (run / "metadata.json").write_text(json.dumps({**meta, "timesteps_done": "lots"}))
    line = one_line_error(capsys, ["status", str(run)])
    assert "timesteps_done must be an integer >= 0, got 'lots'" in line
    (run / "metadata.json").write_text('{"format": ')
    line = one_line_error(capsys, ["status", str(run)])
    assert "metadata.json: unreadable: not valid JSON" in line and "no config.toml" not in line
    # A damaged evaluations.csv is set aside, and the training's log goes on.
    (run / "evaluations.csv").write_bytes(bytes(range(256)))
    with pytest.raises(runs.RunError, match=r"evaluations\.csv: damaged"):
        runs.read_evaluations(run)
    runs.append_evaluations(run, [{"session": 1, "timesteps": 2048, "manoeuvre": "climb"}])
    assert (run / "evaluations.csv.damaged").read_bytes() == bytes(range(256))
    assert [r["timesteps"] for r in runs.read_evaluations(run)] == ["2048"]
    assert "kept as evaluations.csv.damaged" in capsys.readouterr().err
