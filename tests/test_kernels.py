"""Reproducible training: the same weights whichever CPU kernels torch would pick by itself.

Each training runs in its own process, since torch reads its kernel choice once per process;
ATEN_CPU_CAPABILITY plays the part of a different machine's CPU.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from jsbsim_mxs.training import kernels
from jsbsim_mxs.training.config import load_preset

ROOT = Path(__file__).resolve().parents[1]
WIDEST = kernels.best_capability()


def _env(capability: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k not in kernels.REPRODUCIBLE_ENV}
    env.update(ATEN_CPU_CAPABILITY=capability, PYTHONPATH=str(ROOT))
    return env


def _train(out: Path, capability: str, *extra: str) -> str:
    """Train 1,024 steps of run E (two PPO updates) in a new process; the weights' digest."""
    subprocess.run([sys.executable, "-m", "jsbsim_mxs.cli", "train", "--preset", "E",
                    "--steps", "1024", "--set", "ppo.n_steps=512", "--no-eval", "--no-progress",
                    "--out", str(out), *extra], env=_env(capability), check=True,
                   capture_output=True, timeout=120)
    import torch

    with zipfile.ZipFile(out / "model.zip") as zf:
        params = torch.load(io.BytesIO(zf.read("policy.pth")), map_location="cpu")
    digest = hashlib.sha256()
    for name in sorted(params):
        digest.update(name.encode() + params[name].numpy().tobytes())
    return digest.hexdigest()


needs_wide = pytest.mark.skipif(WIDEST not in ("avx2", "avx512"),
                                reason="this CPU has only ATen's default kernels")


@needs_wide
def test_reproducible_training_is_identical_across_kernel_sets(tmp_path: Path) -> None:
    a = _train(tmp_path / "wide", WIDEST)
    b = _train(tmp_path / "default", "default")
    assert a == b
    meta = json.loads((tmp_path / "wide" / "metadata.json").read_text())
    assert meta["kernels"]["reproducible"] is True
    assert meta["kernels"]["aten_cpu_capability"] == "DEFAULT"
    assert meta["kernels"]["mkl_cbwr"] == "COMPATIBLE"


@needs_wide
def test_machine_kernels_give_other_weights(tmp_path: Path) -> None:
    # The bench above can fail: off, the kernel sets do give different weights.
    a = _train(tmp_path / "wide", WIDEST, "--set", "train.reproducible=false")
    b = _train(tmp_path / "default", "default", "--set", "train.reproducible=false")
    assert a != b
    meta = json.loads((tmp_path / "wide" / "metadata.json").read_text())
    assert meta["kernels"]["reproducible"] is False
    assert meta["kernels"]["aten_cpu_capability"] == WIDEST.upper()


@needs_wide
def test_too_late_is_refused() -> None:
    code = ("import torch; torch.ones(3).sum(); from jsbsim_mxs.training import kernels\n"
            "try:\n    kernels.apply()\nexcept kernels.KernelError as e:\n    print(e)")
    out = subprocess.run([sys.executable, "-c", code], env=_env(WIDEST), capture_output=True,
                         text=True, check=True, timeout=60).stdout
    assert "already runs on its" in out and "train.reproducible = false" in out


def test_config_writes_reproducible_only_when_off() -> None:
    cfg = load_preset("E")
    assert cfg.train["reproducible"] is True and "reproducible" not in cfg.to_toml()
    off = cfg.with_overrides({"train.reproducible": False})
    assert "reproducible = false" in off.to_toml()
    with pytest.raises(ValueError, match="reproducible"):
        cfg.with_overrides({"train.reproducible": "yes"})
