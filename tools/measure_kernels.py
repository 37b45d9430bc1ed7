"""Which CPU kernel settings make training identical, and what they cost.

Trains run E for --steps steps (no evaluation) once per setting below and trial, each in a new
process (torch and MKL choose their kernels once per process), and prints, per setting, the
digest of the trained policy's weights and steps/s by wall clock and by the process's CPU time
(the second is steadier on a shared machine). Settings: ATEN_CPU_CAPABILITY default/avx2/avx512
and MKL_CBWR unset/AUTO/AVX2/COMPATIBLE with the reproducible default off (so the environment
decides), torch's deterministic mode and oneDNN off, and the reproducible default itself
launched under each ATEN_CPU_CAPABILITY. Settings are interleaved across trials. Usage:

    taskset -c 1 python tools/measure_kernels.py [--steps 8192] [--trials 2] [--quick]
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from jsbsim_mxs.usage import run_tool

ROOT = Path(__file__).resolve().parents[1]
OFF = {"train.reproducible": False}
# label -> (environment, config overrides, child flags)
SETTINGS: dict[str, tuple[dict[str, str], dict[str, object], list[str]]] = {
    "machine (nothing set)": ({}, OFF, []),
    "aten default": ({"ATEN_CPU_CAPABILITY": "default"}, OFF, []),
    "aten avx2": ({"ATEN_CPU_CAPABILITY": "avx2"}, OFF, []),
    "aten avx512": ({"ATEN_CPU_CAPABILITY": "avx512"}, OFF, []),
    "aten avx512, MKL_CBWR=AUTO": ({"ATEN_CPU_CAPABILITY": "avx512", "MKL_CBWR": "AUTO"}, OFF,
                                   []),
    "aten avx512, MKL_CBWR=AVX2": ({"ATEN_CPU_CAPABILITY": "avx512", "MKL_CBWR": "AVX2"}, OFF,
                                   []),
    "aten avx2, MKL_CBWR=AVX2": ({"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AVX2"}, OFF, []),
    "aten avx2, MKL_CBWR=COMPATIBLE": ({"ATEN_CPU_CAPABILITY": "avx2",
                                        "MKL_CBWR": "COMPATIBLE"}, OFF, []),
    "aten default, MKL_CBWR=COMPATIBLE,STRICT": ({"ATEN_CPU_CAPABILITY": "default",
                                                  "MKL_CBWR": "COMPATIBLE,STRICT"}, OFF, []),
    "aten avx2, MKL_CBWR=AVX2, deterministic": ({"ATEN_CPU_CAPABILITY": "avx2",
                                                 "MKL_CBWR": "AVX2"}, OFF, ["deterministic"]),
    "aten avx2, MKL_CBWR=AVX2, oneDNN off": ({"ATEN_CPU_CAPABILITY": "avx2",
                                              "MKL_CBWR": "AVX2"}, OFF, ["no-mkldnn"]),
    "reproducible default, launched under avx512": ({"ATEN_CPU_CAPABILITY": "avx512"}, {}, []),
    "reproducible default, launched under avx2": ({"ATEN_CPU_CAPABILITY": "avx2"}, {}, []),
    "reproducible default, launched under default": ({"ATEN_CPU_CAPABILITY": "default"}, {},
                                                     []),
}
QUICK = ("machine (nothing set)", "reproducible default, launched under avx512",
         "aten default, MKL_CBWR=COMPATIBLE,STRICT")


def child(out: str, steps: int, overrides: dict[str, object], flags: list[str]) -> None:
    import torch

    if "deterministic" in flags:
        torch.use_deterministic_algorithms(True)
    if "no-mkldnn" in flags:
        torch.backends.mkldnn.enabled = False
    from jsbsim_mxs.training.config import load_preset
    from jsbsim_mxs.training.train import train

    cfg = load_preset("E").with_overrides({"train.timesteps": steps, "train.eval_every": 0,
                                           "train.checkpoint_every": 10**9, **overrides})
    t0, c0 = time.perf_counter(), time.process_time()
    train(cfg, Path(out), progress=False, argv=["measure_kernels"])
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    with zipfile.ZipFile(Path(out) / "model.zip") as zf:
        params = torch.load(io.BytesIO(zf.read("policy.pth")), map_location="cpu")
    digest = hashlib.sha256()
    for name in sorted(params):
        digest.update(name.encode() + params[name].numpy().tobytes())
    meta = json.loads((Path(out) / "metadata.json").read_text())
    print(json.dumps({"weights": digest.hexdigest()[:16], "steps_per_s": steps / wall,
                      "cpu_steps_per_s": steps / cpu, "kernels": meta["kernels"]}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8192)
    ap.add_argument("--trials", type=int, default=2)
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        out, overrides, flags = args.child
        child(out, args.steps, json.loads(overrides), json.loads(flags))
        return
    labels = QUICK if args.quick else tuple(SETTINGS)
    results: dict[str, list[dict]] = {label: [] for label in labels}
    base = {k: v for k, v in os.environ.items() if k not in ("ATEN_CPU_CAPABILITY", "MKL_CBWR")}
    with tempfile.TemporaryDirectory() as tmp:
        for trial in range(args.trials):
            for i, label in enumerate(labels):
                env, overrides, flags = SETTINGS[label]
                out = Path(tmp) / f"{trial}-{i}"
                proc = subprocess.run(
                    [sys.executable, __file__, "--steps", str(args.steps), "--child", str(out),
                     json.dumps(overrides), json.dumps(flags)],
                    env={**base, **env, "PYTHONPATH": str(ROOT)}, capture_output=True,
                    text=True, check=True)
                results[label].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    report = {}
    for label, rows in results.items():
        k = rows[0]["kernels"]
        report[label] = {
            "weights": sorted({r["weights"] for r in rows}),
            "aten": k["aten_cpu_capability"], "mkl_cbwr": k["mkl_cbwr"],
            "steps_per_s": [round(r["steps_per_s"]) for r in rows],
            "cpu_steps_per_s": [round(r["cpu_steps_per_s"]) for r in rows]}
    print(json.dumps({"steps": args.steps, "cpu": k["cpu"],
                      "cpu_best_capability": k["cpu_best_capability"], "settings": report},
                     indent=2))


if __name__ == "__main__":
    sys.exit(run_tool(main))
