"""Measure JSBSim's MIL-spec turbulence as the MXS2 meets it, against MIL-F-8785C.

How it flies and samples: `jsbsim_mxs.flight.turbulence`. Prints the measured standard
deviations of the turbulence's north (along-wind) and down components against the
low-altitude model's sigma_u and sigma_w, with the samples' effective size. Usage:

    python tools/measure_turbulence.py [--seeds 10] [--seconds 330] [--warmup 30] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys

from jsbsim_mxs.flight.turbulence import measure
from jsbsim_mxs.usage import run_tool


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--seconds", type=float, default=330.0)
    ap.add_argument("--warmup", type=float, default=30.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = measure(args.seeds, args.seconds, args.warmup)
    if args.json:
        print(json.dumps(rows))
        return 0
    print(f"{'model':8} {'severity':9} {'h (m)':>7} {'sigma_u':>8} {'MIL':>6} {'ratio':>6} "
          f"{'sigma_w':>8} {'MIL':>6} {'ratio':>6}  effective samples u / w")
    for r in rows:
        print(f"{r['model']:8} {r['severity']:9} {r['height_median_m']:7.1f} "
              f"{r['sigma_u_measured']:8.3f} {r['sigma_u_milspec']:6.3f} "
              f"{r['sigma_u_measured'] / r['sigma_u_milspec']:6.3f} "
              f"{r['sigma_w_measured']:8.3f} {r['sigma_w_milspec']:6.3f} "
              f"{r['sigma_w_measured'] / r['sigma_w_milspec']:6.3f}  "
              f"{r['effective_samples_u']:.0f} / {r['effective_samples_w']:.0f}")
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
