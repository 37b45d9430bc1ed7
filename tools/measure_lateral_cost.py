"""What the lateral model costs per JSBSim frame: the 6-DoF aircraft against the longitudinal-only
build, in symmetric flight (the lateral functions gated off) and in sideslip (all of them on).

Interleaved blocks of 400 frames from a fresh start, the median of each; on a loaded machine
only the ratios mean anything. Usage: python tools/measure_lateral_cost.py [--blocks 60]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

from jsbsim_mxs.aero import xml
from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.flight.sim import Simulator, Start
from jsbsim_mxs.usage import run_tool

FRAMES = 400


def _block(sim: Simulator, start: Start) -> float:
    sim.reset(start)
    run = sim.fdm.run
    t = time.perf_counter()
    for _ in range(FRAMES):
        run()
    return (time.perf_counter() - t) / FRAMES * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--blocks", type=int, default=60)
    args = ap.parse_args()
    fits = load_fits()
    tmp = Path(tempfile.mkdtemp())
    for path, content in xml.generated_files(fits.without_lateral(), tmp).items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content)
    level = Start(15.0, 0.5, 0.034, elevator=-0.077, throttle=0.243)
    slip = Start(15.0, 0.5, 0.034, elevator=-0.077, throttle=0.243, v=1.0, aileron=0.05)
    cases = {"longitudinal build, level": (Simulator(root=tmp), level),
             "6-DoF build, level (gated)": (Simulator(six_dof=True), level),
             "6-DoF build, sideslip": (Simulator(six_dof=True), slip)}
    times: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.blocks):
        for name, (sim, start) in cases.items():
            times[name].append(_block(sim, start))
    base = statistics.median(times["longitudinal build, level"])
    for name, ts in times.items():
        med = statistics.median(ts)
        print(f"{name:28} {med:7.2f} us/frame  ({med / base:.3f} x the longitudinal build)")


if __name__ == "__main__":
    sys.exit(run_tool(main))
