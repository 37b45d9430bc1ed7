"""Does the MXS2 model spin? The spin table of docs/LATERAL.md, flown in JSBSim.

Power off, up-elevator (a fraction of full), full rudder at the stall, aileron neutral, with the
spin (+1) or against it (-1), for 20 s (jsbsim_mxs.flight.spin); the last 6 s measured. Then the
same inputs on the uncertain airframes: the wing strips' and the fin's rate terms at 50% and
150%, the fin's side force at 75% and 125% of the fitted one with the wing-body's slender terms
keeping the sideslip derivatives, and Ixz = +-0.005 kg m^2. Also the wing's Clp(alpha).
Usage: python tools/spin_table.py [--quick] [--json]   (about 2 minutes of CPU; --quick: 20 s)
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.aero.lateral import LateralModel
from jsbsim_mxs.flight.sim import Simulator
from jsbsim_mxs.flight.spin import SpinInputs, SpinResult, fly_spin, variant_root
from jsbsim_mxs.usage import run_tool

ELEVATORS = (0.2, 0.3, 0.4, 0.5, 0.6, 1.0)
AILERONS = (0.0, 1.0, -1.0)
VARIANTS = {  # name: (rate scales, fin factor, Ixz)
    "model": ((1.0, 1.0), 1.0, 0.0),
    "wing rates x0.5": ((0.5, 1.0), 1.0, 0.0), "wing rates x1.5": ((1.5, 1.0), 1.0, 0.0),
    "fin rates x0.5": ((1.0, 0.5), 1.0, 0.0), "fin rates x1.5": ((1.0, 1.5), 1.0, 0.0),
    "fin x0.75 (split)": ((1.0, 1.0), 0.75, 0.0), "fin x1.25 (split)": ((1.0, 1.0), 1.25, 0.0),
    "Ixz -0.005": ((1.0, 1.0), 1.0, -0.005), "Ixz +0.005": ((1.0, 1.0), 1.0, 0.005),
}


def _row(r: SpinResult) -> dict[str, object]:
    return {"spins": r.spins, "kind": r.kind, "alpha_deg": r.alpha_deg,
            "alpha_std_deg": r.alpha_std_deg, "beta_deg": r.beta_deg,
            "rate_dps": r.rate_dps, "turns_per_s": r.turns_per_s,
            "descent_mps": r.descent_mps, "height_per_turn_m": r.height_per_turn_m,
            "airspeed_mps": r.airspeed_mps, "pitch_deg": r.pitch_deg, "bank_deg": r.bank_deg,
            "alpha_range_deg": r.alpha_range_deg, "beta_max_deg": r.beta_max_deg,
            "outside_tunnel": r.outside_tunnel}


def _fmt(name: str, el: float, ail: float, r: dict) -> str:
    hpt = r["height_per_turn_m"]
    hpt = hpt if math.isfinite(hpt) and hpt > 0 else float("nan")
    return (f"{name:18} {el:4.1f} {ail:+4.0f}  {r['kind']:8} {r['alpha_deg']:6.1f} "
            f"{r['alpha_std_deg']:5.1f} "
            f"{r['beta_deg']:6.1f} {r['rate_dps']:6.0f} {r['turns_per_s']:6.2f} "
            f"{r['descent_mps']:6.2f} {hpt:6.1f}"
            f" {r['airspeed_mps']:5.1f} {r['pitch_deg']:6.0f} {r['alpha_range_deg'][1]:6.0f} "
            f"{r['beta_max_deg']:5.0f} {r['outside_tunnel']:5.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the model only, no variants")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    fits = load_fits()
    lat = LateralModel(fits)
    stall = math.degrees(fits.wing_lift.alpha_pos_stall_rad)
    out: dict[str, object] = {"clp_wing": {}, "spins": []}
    for a in (0, 5, 10, 11, 12, 13, 14, 15, 16, 20, 30, 45, 60, 90):
        out["clp_wing"][a] = lat.strips.derivatives(math.radians(a))["clp"]
    variants = {"model": VARIANTS["model"]} if args.quick else VARIANTS
    with tempfile.TemporaryDirectory() as tmp:
        for name, ((wing, fin), fin_factor, ixz) in variants.items():
            root = None
            if fin_factor != 1.0 or ixz:
                root = variant_root(Path(tmp) / name.replace(" ", "_"), fin_factor=fin_factor,
                                    ixz_kgm2=ixz)
            sim = Simulator(root=root, six_dof=True)
            for el in ELEVATORS:
                for ail in AILERONS:
                    r = fly_spin(sim, SpinInputs(aileron=ail, elevator=el, wing_rates=wing,
                                                 fin_rates=fin), stall)
                    out["spins"].append({"variant": name, "elevator": el, "aileron": ail,
                                         **_row(r)})
    if args.json:
        print(json.dumps(out, indent=1))
        return
    print("Wing Clp(alpha) per p b/2V (strips): " + ", ".join(
        f"{a} deg {v:+.2f}" for a, v in out["clp_wing"].items()))
    print(f"\n{'variant':18} {'elev':>4} {'ail':>4}  {'kind':8} {'alpha':>6} {'a std':>5} "
          f"{'beta':>6} {'|w|':>6} {'turn/s':>6} {'desc':>6} {'m/turn':>6} {'V':>5} {'pitch':>6} "
          f"{'a max':>6} {'|b|mx':>5} {'out':>5}")
    for row in out["spins"]:
        print(_fmt(row["variant"], row["elevator"], row["aileron"], row))
    spins = [r for r in out["spins"] if r["spins"]]
    print(f"\n{len(spins)} of {len(out['spins'])} flights spin; per variant: " + ", ".join(
        f"{v} {sum(r['spins'] for r in out['spins'] if r['variant'] == v)}" for v in variants))
    if spins:
        a = np.array([r["alpha_deg"] for r in spins])
        print(f"spinning alpha {a.min():.0f}..{a.max():.0f} deg (all beyond the tunnel's 14 deg)")


if __name__ == "__main__":
    sys.exit(run_tool(main))
