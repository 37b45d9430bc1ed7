"""Observation normalisation (SB3 ``VecNormalize``) of a run, as the policy must see it in flight.

A run trained with ``[normalize]`` learnt on normalised observations, so every flight of its
policy (evaluation during and after training, robustness, plot, link, export) must normalise
them with the statistics the model was saved with, frozen: no update of the statistics, no
reward normalisation. Training saves them with SB3's ``VecNormalize.save``: ``vecnormalize.pkl``
beside model.zip (what ``jsbsim-mxs export`` folds in) and the same bytes as a member
``vecnormalize.pkl`` inside model.zip, best_model.zip and every checkpoint (SB3 ignores members
it does not know), so a checkpoint is resumed, and any saved model flown, with its own.
"""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

VECNORMALIZE = "vecnormalize.pkl"


class ObsNormalizer:
    """``clip((obs - mean) / sqrt(var + epsilon), ±clip)`` in float64, then float32: exactly
    ``VecNormalize.normalize_obs``."""

    def __init__(self, mean: np.ndarray, var: np.ndarray, epsilon: float, clip: float) -> None:
        self.mean = np.array(mean, dtype=np.float64)
        self.var = np.array(var, dtype=np.float64)
        self.epsilon, self.clip = float(epsilon), float(clip)

    @classmethod
    def of(cls, vecnormalize: Any) -> ObsNormalizer | None:
        """A frozen copy of a VecNormalize's observation statistics (None if it keeps the
        observations as they are)."""
        if vecnormalize is None or not vecnormalize.norm_obs:
            return None
        rms = vecnormalize.obs_rms
        return cls(rms.mean, rms.var, vecnormalize.epsilon, vecnormalize.clip_obs)

    def __call__(self, obs: Any) -> np.ndarray:
        x = np.asarray(obs)
        return np.clip((x - self.mean) / np.sqrt(self.var + self.epsilon),
                       -self.clip, self.clip).astype(np.float32)


def dumps(vecnormalize: Any) -> bytes:
    """The bytes ``VecNormalize.save`` writes (the statistics and settings, no env)."""
    return pickle.dumps(vecnormalize)


def loads(data: bytes, where: str) -> Any:
    """A VecNormalize from those bytes, not yet wrapping an env; ValueError naming ``where``."""
    try:
        vn = pickle.loads(data)
        vn.obs_rms  # noqa: B018 - an object without statistics is not one of ours
    except Exception as exc:  # any unpickling failure means the same: unusable
        raise ValueError(f"{where}: not a readable SB3 VecNormalize ({type(exc).__name__})"
                         ) from None
    return vn


def read_member(path: Path) -> bytes | None:
    """The VecNormalize saved inside a model or checkpoint zip (None if there is none)."""
    try:
        with zipfile.ZipFile(path) as zf:
            if VECNORMALIZE not in zf.namelist():
                return None
            return zf.read(VECNORMALIZE)
    except (OSError, zipfile.BadZipFile):
        return None


def write_member(path: Path, data: bytes) -> None:
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(VECNORMALIZE, data)


class NormalizedModel:
    """An SB3 model whose ``predict`` normalises the observation first; everything else is the
    model's own (``policy``, ``observation_space``, ...). ``obs_normalizer`` says how."""

    def __init__(self, model: Any, obs_normalizer: ObsNormalizer) -> None:
        self.model = model
        self.obs_normalizer = obs_normalizer

    def predict(self, observation: Any, state: Any = None, episode_start: Any = None,
                deterministic: bool = False) -> tuple[np.ndarray, Any]:
        return self.model.predict(self.obs_normalizer(observation), state, episode_start,
                                  deterministic)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)


def frozen(model: Any, vecnormalize: Any) -> Any:
    """``model`` flying on observations normalised as ``vecnormalize`` does now (frozen), or the
    model itself when there is nothing to normalise."""
    norm = ObsNormalizer.of(vecnormalize)
    return model if norm is None else NormalizedModel(model, norm)
