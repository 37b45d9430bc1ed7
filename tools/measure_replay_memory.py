"""Peak memory and time of `jsbsim-mxs replay` on a long controls file (it streams).

Writes N rows of the published 15 m/s trim controls to a temporary folder, replays them in a
subprocess and prints its peak resident memory (the child's ru_maxrss) and wall time as JSON.
Usage:

    python tools/measure_replay_memory.py [--rows 1000000]
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.usage import run_tool


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=1_000_000)
    args = ap.parse_args()
    trim = load_fits().published_trim(15.0)
    row = f"{math.radians(trim.elevator_deg)!r},{trim.throttle!r}\n"
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "controls.csv", Path(tmp) / "states.csv"
        with src.open("w") as fh:
            fh.write("elevator,throttle\n")
            for _ in range(args.rows):
                fh.write(row)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "jsbsim_mxs.cli", "replay", str(src), "--out",
                        str(out)], check=True, stdout=subprocess.DEVNULL)
        wall = time.perf_counter() - t0
        peak_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss  # KiB on Linux
        rows_out = sum(1 for _ in out.open()) - 1
    print(json.dumps({"rows": args.rows, "rows_written": rows_out,
                      "peak_rss_mb": round(peak_kb / 1024, 1), "wall_s": round(wall, 1)}))
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
