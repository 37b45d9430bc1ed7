"""Run folders: their layout, metadata, checkpoints, and loading a run's config and model.

Training (`jsbsim_mxs.training.train`) writes a run folder and evaluation
(`jsbsim_mxs.evaluation.evaluate`) reads it; both go through this module, and neither imports the
other.

    runs/NAME/
      config.toml       every setting used, resolved (`load_config` reads it back unchanged)
      metadata.json     status, steps done, wall time summed over sessions, seed, versions, git
                        commit, fits hash, and each training session with its command line
      command.txt       one line per training session: the command that ran it
      model.zip         the final model (once training has finished)
      vecnormalize.pkl  with [normalize]: the VecNormalize statistics of model.zip (the same
                        bytes are inside model.zip, best_model.zip and every checkpoint)
      best_model.zip    the model that did best in the evaluations during training
      evaluations.csv   every evaluation during training
      checkpoints/      ckpt_<steps>_steps.zip, each taken after an update: weights, optimiser,
                        step count and the RNG states of torch, numpy, Python and every env;
                        SAC/TD3: ckpt_<steps>_steps_replay_buffer.pkl beside the newest one
      monitor/          SB3 Monitor episode logs, one CSV per training env
      tb/               TensorBoard logs
      eval/             the evaluation flight: CSVs, summary.json and figures

Every file is written atomically (`jsbsim_mxs.files`). A folder counts as a run when its
metadata.json says so; anything else that is not empty is never written into.

Length: one room, the run folder (what makes one, its lock, metadata, models and checkpoints,
evaluations), shared by training and evaluation so that neither imports the other.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import shlex
import sys
import time
import zipfile
from pathlib import Path
from typing import Any

from ..files import (
    OutputError,
    atomic_path,
    check_output,
    check_output_folder,
    temporaries,
    write_atomic,
)
from . import normalize
from .config import ConfigError, RunConfig
from .config import load_config as _load_config_file

try:  # the lock that tells a live training from a dead one; POSIX only
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None  # type: ignore[assignment]

MODEL = "model.zip"
BEST_MODEL = "best_model.zip"
CONFIG = "config.toml"
METADATA = "metadata.json"
COMMAND = "command.txt"
EVALUATIONS = "evaluations.csv"
CHECKPOINTS = "checkpoints"
MONITOR = "monitor"
TB = "tb"
EVAL = "eval"
LOCK = ".lock"
FORMAT = "jsbsim-mxs run"
FORMAT_VERSION = 1
CHECKPOINT_RE = re.compile(r"^ckpt_(\d+)_steps\.zip$")
REPLAY_RE = re.compile(r"^ckpt_(\d+)_steps_replay_buffer\.pkl$")
VECNORMALIZE = normalize.VECNORMALIZE
#: The zip member of a checkpoint holding the RNG states (SB3 ignores members it does not know).
STATE_MEMBER = "jsbsim_mxs_state.json"
EVALUATION_COLUMNS = ("session", "timesteps", "manoeuvre", "episodes", "success_rate",
                      "terminal_reward_mean", "terminal_reward_std", "episode_reward_mean",
                      "steps_mean", "end_reasons", "best", "wall_time_s",
                      "cpu_time_s")

__all__ = ["BEST_MODEL", "CHECKPOINTS", "CONFIG", "EVAL", "METADATA", "MODEL", "OutputError",
           "RunError", "RunLock", "atomic_path", "check_output", "write_atomic"]


class RunError(ValueError):
    """A run folder that cannot be used; the message names the file."""


# --- what a run folder is ---------------------------------------------------------------------
def _short(value: Any, limit: int = 60) -> str:
    text = json.dumps(value) if not isinstance(value, str) else repr(value)
    return text if len(text) <= limit else text[:limit] + "..."


def _json_file(path: Path) -> Any:
    from ..files import read_input_text

    return json.loads(read_input_text(path))


def _count_field(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= 0


def _number_field(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


#: The metadata fields the commands read, and what each must be (a hand-edited or damaged file
#: is reported naming the field, not a traceback in whichever command reads it first).
METADATA_FIELDS: dict[str, tuple[str, Any]] = {
    "status": ("a string", lambda v: isinstance(v, str)),
    "description": ("a string", lambda v: isinstance(v, str)),
    "timesteps_done": ("an integer >= 0", _count_field),
    "timesteps_planned": ("an integer >= 0", _count_field),
    "wall_time_s": ("a number", _number_field),
    "steps_per_s": ("a number or null", lambda v: v is None or _number_field(v)),
    "last_checkpoint": ("a string or null", lambda v: v is None or isinstance(v, str)),
    "sessions": ("a list", lambda v: isinstance(v, list)),
    "best": ("an object with success_rate, terminal_reward_mean and timesteps, or null",
             lambda v: v is None or (isinstance(v, dict) and all(
                 _number_field(v.get(k)) for k in ("success_rate", "terminal_reward_mean",
                                                   "timesteps")))),
}


def is_run(folder: Path) -> bool:
    """Whether `folder` holds a run of ours (its metadata.json says so; older runs: its keys)."""
    meta = folder / METADATA
    if not meta.is_file() or not (folder / CONFIG).is_file():
        return False
    try:
        data = _json_file(meta)
    except (OSError, ValueError):
        return False
    return isinstance(data, dict) and (
        data.get("format") == FORMAT or {"fits_sha256", "seed", "timesteps_planned"} <= set(data))


def check_new_folder(out: Path) -> None:
    """Refuse a destination for a new run that is not absent or an empty folder."""
    if not str(out):
        raise RunError("--out is empty; give a run folder")
    if out.exists():
        if not out.is_dir():
            raise RunError(f"{out}: exists and is not a folder; choose another --out")
        entries = sorted(p.name for p in out.iterdir())
        if not entries:
            return
        if is_run(out):
            raise RunError(f"{out} already holds a run; choose another --out or "
                           f"`jsbsim-mxs train --resume {out}`")
        raise RunError(f"{out}: not empty ({len(entries)} entries, e.g. {entries[0]!r}) and not "
                       "a jsbsim-mxs run folder; choose a new or an empty folder")
    if out.is_symlink():
        raise RunError(f"{out}: is a broken symbolic link")
    anc = out.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise RunError(f"{out}: cannot be created: {anc} is not a folder")
    try:
        check_output_folder(out)
    except OutputError as exc:
        raise RunError(str(exc)) from None


#: What training writes into a run folder: what a restart of a run with nothing saved clears.
RUN_ENTRIES = (CONFIG, METADATA, COMMAND, MODEL, VECNORMALIZE, BEST_MODEL, EVALUATIONS,
               CHECKPOINTS, MONITOR, TB, EVAL, LOCK)


def killed_before_checkpoint(run: Path) -> bool:
    """Whether `run` is a run whose training died (kill -9, a crash) before it saved anything
    to resume from: no live trainer, not finished, no model and no valid checkpoint. Such a
    run can only be started again."""
    if not is_run(run) or is_active(run) or (run / MODEL).exists():
        return False
    try:
        meta = read_metadata(run)
    except RunError:
        return False
    if meta.get("status") == "finished":
        return False
    # No checkpoint file at all: nothing is lost by starting over. Damaged ones are kept and
    # reported (newest_valid_checkpoint), not cleared away.
    return not list_checkpoints(run)


def clear_for_restart(run: Path) -> None:
    """Remove what a training wrote into `run` (see `killed_before_checkpoint`), so the same
    run can start again from step 0; files of others in the folder are left."""
    import shutil

    for name in RUN_ENTRIES:
        path = run / name
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path)
        elif path.exists() or path.is_symlink():
            path.unlink()
    for tmp in temporaries(run):
        tmp.unlink(missing_ok=True)


def parse_run_spec(text: str) -> tuple[Path, bool]:
    """`RUN` or `RUN@best` (that run's best_model.zip) as the folder and whether it is the best
    model; any other `@` suffix is a RunError naming it."""
    path, at, which = text.rpartition("@") if "@" in text else (text, "", "")
    if at and which != "best":
        raise RunError(f"{text}: only RUN@best names another model than RUN's model.zip")
    return Path(path), bool(at)


def require_run(run: Path) -> None:
    if not run.is_dir():
        raise RunError(f"{run}: no such run folder" if not run.exists() else
                       f"{run}: is not a folder (a run is a folder)")
    if (run / CONFIG).is_file() and (run / METADATA).is_file() and not is_run(run):
        read_metadata(run)  # says what is wrong with it
        raise RunError(f"{run / METADATA}: not written by `jsbsim-mxs train` (no format "
                       f"{FORMAT!r})")
    if not is_run(run):
        raise RunError(f"{run}: not a jsbsim-mxs run folder (no config.toml and metadata.json "
                       "written by `jsbsim-mxs train`)")


def load_config(run: Path) -> RunConfig:
    """The run's config.toml, validated."""
    path = run / CONFIG
    if not path.is_file():
        raise RunError(f"{run}: not a run folder (no {CONFIG})")
    try:
        cfg = _load_config_file(path)
    except ConfigError as exc:
        raise RunError(str(exc)) from None
    return cfg


def check_trained_manoeuvres(run: Path, cfg: RunConfig) -> None:
    """A config.toml edited to fly other manoeuvres than the run was trained on (metadata.json
    records those) would evaluate, export or resume the model on a task it never saw."""
    try:
        trained = _json_file(run / METADATA).get("manoeuvres")
    except (OSError, ValueError, AttributeError):
        return  # no or a damaged metadata.json: reported by whoever reads it
    if not isinstance(trained, dict) or not all(isinstance(v, dict) for v in trained.values()):
        return  # runs from before the record
    was = sorted(str(v.get("spec")) for v in trained.values())
    now = sorted(cfg.env["manoeuvres"] or (cfg.env["manoeuvre"],))
    if was != now:
        raise RunError(f"{run / CONFIG} flies {', '.join(now)}, but the run was trained on "
                       f"{', '.join(was)} ({METADATA}); was config.toml edited? Put it back, or "
                       "train a new run")


# --- liveness ---------------------------------------------------------------------------------
class RunLock:
    """Held by the process that trains a run, for as long as it trains. The kernel drops it when
    the process dies, however it dies, so a free lock means a "running" status is stale."""

    def __init__(self, run: Path) -> None:
        self.run = run
        self.fd: int | None = None

    def acquire(self) -> RunLock:
        if fcntl is None:  # pragma: no cover
            return self
        try:
            fd = os.open(self.run / LOCK, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise RunError(f"{self.run / LOCK}: cannot open ({exc.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise RunError(f"{self.run}: another process is training this run right now "
                           "(see metadata.json for its pid)") from None
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)  # closing drops the flock
            self.fd = None

    def __enter__(self) -> RunLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()


def is_active(run: Path) -> bool:
    """Whether a live process holds the run's lock (is training it now)."""
    if fcntl is None or not (run / LOCK).is_file():  # pragma: no cover - no lock, no trainer
        return False
    try:
        fd = os.open(run / LOCK, os.O_RDONLY)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


# --- metadata ---------------------------------------------------------------------------------
def read_metadata(run: Path) -> dict[str, Any]:
    """metadata.json, with a "running" status that no live process backs reported as
    "interrupted" (the process was killed; its last heartbeat says when)."""
    path = run / METADATA
    if not path.exists():
        raise RunError(f"{run}: not a run folder (no {METADATA})")
    try:
        meta = _json_file(path)
    except (OSError, ValueError) as exc:
        why = exc.why if hasattr(exc, "why") else f"not valid JSON ({exc})" if isinstance(
            exc, json.JSONDecodeError) else type(exc).__name__
        raise RunError(f"{path}: unreadable: {why}") from None
    if not isinstance(meta, dict):
        raise RunError(f"{path}: not a JSON object")
    for key, (what, ok) in METADATA_FIELDS.items():
        if key in meta and not ok(meta[key]):
            raise RunError(f"{path}: {key} must be {what}, got {_short(meta[key])} (damaged or "
                           "edited by hand)")
    if meta.get("status") == "running" and not is_active(run):
        meta["status"] = "interrupted"
        meta["status_note"] = (
            f"process {meta.get('pid', '?')} on {meta.get('host', '?')} stopped without saying "
            f"so (killed?); last heartbeat {meta.get('heartbeat', '?')} at "
            f"{meta.get('timesteps_done', 0):,} steps")
    return meta


def write_metadata(run: Path, meta: dict[str, Any]) -> None:
    write_atomic(run / METADATA, json.dumps(meta, indent=2, sort_keys=True) + "\n")


def append_command(run: Path, argv: list[str]) -> None:
    path = run / COMMAND
    old = path.read_text(encoding="utf-8") if path.is_file() else ""
    line = f"{time.strftime('%Y-%m-%dT%H:%M:%S%z')}  {shlex.join(argv)}\n"
    write_atomic(path, old + line)


# --- models and checkpoints -------------------------------------------------------------------
def model_problem(path: Path) -> str | None:
    """Why `path` is not a model SB3 can load (None if it looks whole): a zip with the members
    SB3 writes, every CRC intact, and a `data` member that parses."""
    if path.is_symlink() or not path.is_file():
        return "missing" if not path.exists() else "not a regular file"
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            for member in ("data", "policy.pth"):
                if member not in names:
                    return f"not an SB3 model (no {member!r} inside)"
            bad = zf.testzip()
            if bad is not None:
                return f"damaged ({bad!r} fails its CRC check)"
            json.loads(zf.read("data"))
    except zipfile.BadZipFile:
        return "truncated or not a zip file" if path.stat().st_size else "empty"
    except (OSError, ValueError, EOFError, zipfile.LargeZipFile) as exc:
        return f"unreadable ({type(exc).__name__})"
    return None


def list_checkpoints(run: Path) -> list[tuple[int, Path]]:
    """(steps, path) of every checkpoint file name, oldest first (valid or not)."""
    folder = run / CHECKPOINTS
    if not folder.is_dir():
        return []
    found = []
    for p in folder.iterdir():
        m = CHECKPOINT_RE.match(p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found)


def newest_valid_checkpoint(run: Path) -> tuple[Path, int, list[str]]:
    """The newest checkpoint that is whole, and a note for each newer one skipped."""
    notes: list[str] = []
    for steps, path in reversed(list_checkpoints(run)):
        problem = model_problem(path)
        if problem is None:
            return path, steps, notes
        notes.append(f"skipping {path.name}: {problem}")
    where = run / CHECKPOINTS
    detail = f" ({'; '.join(notes)})" if notes else ""
    raise RunError(f"{where}: no valid checkpoint to resume from{detail}")


def clean_temporaries(run: Path) -> list[Path]:
    """Remove what a killed writer left behind (call while holding the run's lock)."""
    removed = []
    for folder in (run, run / CHECKPOINTS):
        for p in temporaries(folder):
            with contextlib.suppress(OSError):
                p.unlink()
                removed.append(p)
    return removed


def save_model(model: Any, path: Path, state: dict[str, Any] | None = None,
               vecnormalize: bytes | None = None) -> Path:
    """`model.save` to a temporary name, the RNG `state` and the VecNormalize statistics added
    inside, then one rename."""
    with atomic_path(path, suffix=".zip") as tmp:
        model.save(tmp)
        if state is not None:
            with zipfile.ZipFile(tmp, "a", compression=zipfile.ZIP_DEFLATED) as zf:
                zf.writestr(STATE_MEMBER, json.dumps(state))
        if vecnormalize is not None:
            normalize.write_member(tmp, vecnormalize)
    return path


def save_vecnormalize(run: Path, data: bytes) -> Path:
    """vecnormalize.pkl beside model.zip (the bytes VecNormalize.save writes)."""
    return write_atomic(run / VECNORMALIZE, data)


def replay_buffer_path(checkpoint: Path) -> Path:
    """Where the replay buffer of an off-policy checkpoint is saved."""
    return checkpoint.with_name(checkpoint.name.removesuffix(".zip") + "_replay_buffer.pkl")


def save_replay_buffer(model: Any, checkpoint: Path) -> Path:
    """The model's replay buffer beside `checkpoint` (written before the checkpoint itself, so
    a checkpoint never lacks the buffer it was taken with)."""
    path = replay_buffer_path(checkpoint)
    with atomic_path(path, suffix=".pkl") as tmp:
        model.save_replay_buffer(tmp)
    return path


def prune_replay_buffers(checkpoint: Path) -> None:
    """Remove the replay buffers of checkpoints older than `checkpoint`: a buffer holds up to
    buffer_size x (2 observations + action + reward), so only the newest is kept."""
    keep = replay_buffer_path(checkpoint)
    for p in checkpoint.parent.iterdir():
        if REPLAY_RE.match(p.name) and p != keep:
            with contextlib.suppress(OSError):
                p.unlink()


def read_state(path: Path) -> dict[str, Any] | None:
    """The RNG states saved inside a checkpoint (None for checkpoints that have none)."""
    try:
        with zipfile.ZipFile(path) as zf:
            if STATE_MEMBER not in zf.namelist():
                return None
            return json.loads(zf.read(STATE_MEMBER))
    except (OSError, ValueError, zipfile.BadZipFile):
        return None


def _config_or_none(run: Path) -> RunConfig | None:
    try:
        return load_config(run)
    except RunError:
        return None  # no readable config: a PPO model, as older runs had


def load_model(run: Path, name: str = MODEL, **kwargs: Any) -> Any:
    """A run's model (model.zip by default), of the run's algorithm, on the CPU. A model saved
    with observation normalisation comes back normalising, frozen (`normalize.NormalizedModel`):
    with the statistics saved inside that zip, else, for model.zip of a run whose config
    normalises, vecnormalize.pkl beside it."""
    from .algorithms import model_class

    path = run / name
    if not path.exists():
        hint = (f" (is the run finished? `jsbsim-mxs train --resume {run}` continues it)"
                if name == MODEL else
                " (trained without evaluations during training: --no-eval or eval_every = 0)"
                if name == BEST_MODEL else "")
        raise RunError(f"{path}: no trained model{hint}")
    problem = model_problem(path)
    if problem:
        raise RunError(f"{path}: {problem}")
    cfg = _config_or_none(run)
    if cfg is not None:
        check_trained_manoeuvres(run, cfg)
    algo = cfg.algo if cfg is not None else "PPO"
    try:
        model = model_class(algo).load(path, device="cpu", **kwargs)
    except Exception as exc:  # SB3 raises anything from AssertionError to pickle errors
        first = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else ""
        raise RunError(f"{path}: not a loadable {algo} model ({type(exc).__name__}"
                       f"{': ' + first if first else ''})") from None
    beside = cfg is not None and cfg.normalized
    return normalize.frozen(model, load_vecnormalize(run, name, beside=beside))


def load_vecnormalize(run: Path, name: str = MODEL, *, beside: bool = True) -> Any:
    """The VecNormalize saved with model `name` of `run` (not wrapping an env), or None: the
    member inside the zip, else for model.zip (with `beside`) vecnormalize.pkl beside it."""
    path = run / name
    data = normalize.read_member(path)
    where = f"{path} ({VECNORMALIZE})"
    if data is None and beside and name == MODEL and (run / VECNORMALIZE).is_file():
        where = str(run / VECNORMALIZE)
        try:
            data = (run / VECNORMALIZE).read_bytes()
        except OSError as exc:
            raise RunError(f"{where}: unreadable ({exc.strerror})") from None
    if data is None:
        return None
    try:
        return normalize.loads(data, where)
    except ValueError as exc:
        raise RunError(str(exc)) from None


# --- evaluations during training --------------------------------------------------------------
def read_evaluations(run: Path) -> list[dict[str, str]]:
    """The rows of evaluations.csv ([] if there is none); RunError if it is damaged."""
    from ..files import InputError, input_lines

    path = run / EVALUATIONS
    if not path.exists():
        return []
    try:
        reader = csv.DictReader(input_lines(path))
        rows = list(reader)
    except (InputError, csv.Error) as exc:
        raise RunError(f"{path}: damaged ({getattr(exc, 'why', exc)})") from None
    names = list(reader.fieldnames or ())
    if rows and ("timesteps" not in names or not set(names) <= set(EVALUATION_COLUMNS)):
        raise RunError(f"{path}: damaged (header {_short(reader.fieldnames)}, expected "
                       f"{','.join(EVALUATION_COLUMNS)})")
    if any(None in row or None in row.values() for row in rows):
        raise RunError(f"{path}: damaged (a row with more or fewer cells than the header)")
    return rows


def append_evaluations(run: Path, rows: list[dict[str, Any]]) -> None:
    """Rewrite evaluations.csv with `rows` added (a small file; atomic every time). A damaged
    file is set aside (evaluations.csv.damaged) and a new one begun, so that a training, and
    every resume of it, does not fail over its log."""
    try:
        old = read_evaluations(run)
    except RunError as exc:
        aside = run / f"{EVALUATIONS}.damaged"
        os.replace(run / EVALUATIONS, aside)
        print(f"note: {exc}; kept as {aside.name}, starting a new {EVALUATIONS}",
              file=sys.stderr)
        old = []
    buf = io.StringIO()
    writer = csv.DictWriter(buf, EVALUATION_COLUMNS, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    writer.writerows(old)
    writer.writerows(rows)
    write_atomic(run / EVALUATIONS, buf.getvalue())
