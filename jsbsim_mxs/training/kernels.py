"""The CPU kernels training runs on, chosen so a run's trajectory is the same on any x86 machine.

PPO amplifies the last bit of a float into a different agent within a few hundred thousand steps,
and the last bit depends on which kernels torch and MKL pick for the CPU at hand: ATen's
vectorised loops (`ATEN_CPU_CAPABILITY`: default, avx2, avx512) and MKL's matrix products (its
dispatch differs by ISA and by vendor; `MKL_CBWR` fixes it). Measured on an AMD EPYC (torch
2.13, AVX512), a short run E gave one set of weights under avx2 and avx512 and another under
default, and MKL gave a third unless `MKL_CBWR` was set; MKL's named branches (AVX2, AVX512)
exist only on Intel processors and fall back to AUTO elsewhere, so only COMPATIBLE (SSE2, no
approximate reciprocals) is the same on Intel and AMD. Threads (one per process), torch's
deterministic mode and oneDNN changed nothing for these networks (`tools/measure_kernels.py`).

`train.reproducible = true` (the default) therefore trains on ATen's default kernels and MKL's
COMPATIBLE branch, with one torch thread: the same float operations on every x86-64 CPU. Both
are read by torch and MKL at their first use in the process, so `apply` must run before
anything computes with torch (the CLI and `jsbsim_mxs.training.train.train` call it first
thing; a Python program that uses torch before training calls `apply()` at its start, or sets
`ATEN_CPU_CAPABILITY=default MKL_CBWR=COMPATIBLE` in the environment). ATen's choice can be
checked afterwards, and a wrong one is refused; MKL's cannot be read back, so it is recorded as
set. `train.reproducible = false` keeps the machine's fastest kernels (and whatever the
environment says).
"""

from __future__ import annotations

import os
import platform
from pathlib import Path
from typing import Any

# Read by ATen and MKL when torch first computes (not at import).
REPRODUCIBLE_ENV = {"ATEN_CPU_CAPABILITY": "default", "MKL_CBWR": "COMPATIBLE"}
THREADS_ENV = "JSBSIM_MXS_TORCH_THREADS"


class KernelError(RuntimeError):
    """Reproducible kernels were asked for after torch had already chosen others."""


def cpu_model() -> str:
    """The CPU's model name (Linux: /proc/cpuinfo), or what `platform` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def best_capability() -> str:
    """The widest ATen kernel set this CPU supports, from its flags (Linux), else "unknown"."""
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return "unknown"
    flags = next((set(line.partition(":")[2].split()) for line in text.splitlines()
                  if line.startswith("flags")), set())
    if {"avx512f", "avx512bw", "avx512vl", "avx512dq"} <= flags:
        return "avx512"
    if {"avx2", "fma"} <= flags:
        return "avx2"
    return "default"


def apply(reproducible: bool = True) -> dict[str, Any]:
    """Set the kernels and thread count training uses in this process; returns `settings()`.

    Raises KernelError when `reproducible` and torch already runs on other ATen kernels (it
    computed something before this was called)."""
    if reproducible:
        os.environ.update(REPRODUCIBLE_ENV)
    import torch

    # One thread per process: these networks are tiny, and two runs share two cores.
    torch.set_num_threads(int(os.environ.get(THREADS_ENV, "1")))
    chosen = torch.backends.cpu.get_cpu_capability()
    if reproducible and chosen != "DEFAULT":
        raise KernelError(
            f"torch already runs on its {chosen} kernels in this process (it computed before "
            "training started); "
            "reproducible training needs ATEN_CPU_CAPABILITY=default and MKL_CBWR=COMPATIBLE "
            "set before torch computes anything: set them in the environment, call "
            "jsbsim_mxs.training.kernels.apply() first, or set train.reproducible = false")
    return settings(reproducible)


def settings(reproducible: bool) -> dict[str, Any]:
    """What a run's metadata.json records about the kernels it trained on."""
    import torch

    return {
        "reproducible": bool(reproducible),
        "aten_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "mkl_cbwr": os.environ.get("MKL_CBWR"),
        "torch_threads": torch.get_num_threads(),
        "deterministic_algorithms": torch.are_deterministic_algorithms_enabled(),
        "mkldnn": bool(torch.backends.mkldnn.enabled),
        "cpu": cpu_model(),
        "cpu_best_capability": best_capability(),
    }


def apply_for_run(run: Path) -> dict[str, Any] | None:
    """The kernels `run` trained on, for flying it again in a new process: reproducible ones if
    its metadata says so, else the machine's own (runs from before kernels were recorded).
    None when the run's metadata cannot be read (whoever reads the run next says why)."""
    import json

    try:
        meta = json.loads((Path(run) / "metadata.json").read_text())
    except (OSError, ValueError):
        return None
    recorded = meta.get("kernels") if isinstance(meta, dict) else None
    return apply(bool(isinstance(recorded, dict) and recorded.get("reproducible")))
