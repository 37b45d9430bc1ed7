"""Start a training from another run's weights (`train.init_from`): a curriculum, or a fine-tune.

`init_from` names a trained run folder (its model.zip) or a model file in one (RUN/best_model.zip,
RUN/checkpoints/ckpt_N_steps.zip). The new model keeps its own optimiser, seed and settings; only
the policy's weights (actor and critic), and with `[normalize]` the observation statistics, are
taken over, so the first rollout flies the source's policy. Both runs must train the same
algorithm on the same observation and action spaces with the same network and normalisation;
anything else is a RunError naming the file and what differs, before anything is written.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from . import runs
from .config import RunConfig
from .runs import RunError


def source_of(init_from: str) -> tuple[Path, str]:
    """(run folder, model file name) that `init_from` names."""
    path = Path(init_from).expanduser()
    if path.suffix == ".zip":
        run = path.parent.parent if path.parent.name == "checkpoints" else path.parent
        return run, str(path.relative_to(run))
    return path, runs.MODEL


def check(cfg: RunConfig) -> dict[str, Any] | None:
    """The source of `cfg`'s `train.init_from` checked against `cfg` (None if unset): its
    resolved path and sha256, for the new run's metadata."""
    init_from = cfg.train.get("init_from", "")
    if not init_from:
        return None
    run, name = source_of(init_from)
    where = f"train.init_from = {init_from!r}"
    if not (run / name).is_file():
        raise RunError(f"{where}: no such model file {run / name}")
    theirs = runs.load_config(run)
    for what, mine, other in (("algorithm", cfg.algo, theirs.algo),
                              ("[policy]", cfg.policy, theirs.policy),
                              ("observation normalisation", cfg.normalized, theirs.normalized)):
        if mine != other:
            raise RunError(f"{where}: its {what} is {other!r}, this run's {mine!r}")
    data = (run / name).read_bytes()
    return {"path": str((run / name).resolve()), "sha256": hashlib.sha256(data).hexdigest()}


def apply(model: Any, venv: Any, source: dict[str, Any]) -> None:
    """Copy the source's policy weights (and observation statistics) into `model` and `venv`."""
    path = Path(source["path"])
    run, name = source_of(str(path))
    theirs = runs.load_model(run, name)
    mine_state, their_state = model.policy.state_dict(), theirs.policy.state_dict()
    extra = sorted(set(their_state) - set(mine_state))
    if extra:
        raise RunError(f"{path}: policy tensor {extra[0]} has no place in this run's network")
    for key, tensor in mine_state.items():
        other = their_state.get(key)
        if other is None or tuple(other.shape) != tuple(tensor.shape):
            got = "missing" if other is None else f"shape {tuple(other.shape)}"
            raise RunError(f"{path}: policy tensor {key} is {got}, this run needs "
                           f"{tuple(tensor.shape)} (another observation, action or network?)")
    model.policy.load_state_dict(their_state, strict=True)
    norm = getattr(theirs, "obs_normalizer", None)
    if norm is not None and hasattr(venv, "obs_rms"):
        venv.obs_rms.mean = norm.mean.copy()
        venv.obs_rms.var = norm.var.copy()
        # The statistics stand for the source's samples, not for none: they move on slowly.
        done = runs.read_metadata(run).get("timesteps_done") or 1
        venv.obs_rms.count = float(done)
