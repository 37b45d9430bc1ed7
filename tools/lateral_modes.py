"""Linear lateral-directional modes of the MXS2 about its 15 m/s trim, and their sensitivity.

Linearises the 6-DoF reference equations (jsbsim_mxs.aero.sixdof) numerically about the wings-level
trim at the airspeed given, prints the roll subsidence, spiral and Dutch roll eigenvalues with
time constants, damping and period, then the same with each rate term (the wing strips', the
fin's) at 50% and 150%, and with an assumed product of inertia Ixz = +-0.005 kg m^2.
Usage: python tools/lateral_modes.py [--airspeed 15] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from jsbsim_mxs.aero.fits import load_fits
from jsbsim_mxs.aero.sixdof import ModeReport, lateral_modes, rate_sensitivity
from jsbsim_mxs.usage import run_tool

IXZ_GUESS = 0.005  # kg m^2: about 0.1 sqrt(Ixx Izz), a generous bound for this airframe


def _row(rep: ModeReport) -> dict[str, float]:
    m = rep.modes
    return {
        "roll_eig": m["roll"].eigenvalue.real, "roll_tau_s": m["roll"].time_constant,
        "spiral_eig": m["spiral"].eigenvalue.real,
        "spiral_time_to_double_s": (m["spiral"].time_to_double_or_half
                                    if not m["spiral"].stable else -m["spiral"].time_constant),
        "dutch_eig_re": m["dutch_roll"].eigenvalue.real,
        "dutch_eig_im": m["dutch_roll"].eigenvalue.imag,
        "dutch_damping": m["dutch_roll"].damping, "dutch_wn": m["dutch_roll"].natural_frequency,
        "dutch_period_s": m["dutch_roll"].period,
        "roll_rate_per_deg_aileron_dps": rep.roll_rate_per_aileron,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--airspeed", type=float, default=15.0)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    fits = load_fits()
    base = lateral_modes(fits, args.airspeed)
    sens = rate_sensitivity(fits, airspeed=args.airspeed)
    ixz = {s: lateral_modes(fits, args.airspeed, ixz=s * IXZ_GUESS) for s in (-1, 1)}
    if args.json:
        print(json.dumps({"trim": base.trim.__dict__, "base": _row(base),
                          "rates": {k: {str(f): _row(r) for f, r in v.items()}
                                    for k, v in sens.items()},
                          "ixz": {str(s * IXZ_GUESS): _row(r) for s, r in ixz.items()}},
                         indent=1))
        return
    t = base.trim
    print(f"Trim at {t.airspeed:g} m/s (reference equations): alpha {math.degrees(t.alpha):.4f} "
          f"deg, elevator {math.degrees(t.elevator):.4f} deg, throttle {t.throttle:.5f} "
          f"(residual {t.residual:.1e})")
    print("Lateral matrix over (v m/s, p rad/s, r rad/s, phi rad):")
    for row in base.matrix:
        print("  " + " ".join(f"{x:10.4f}" for x in row))
    m = base.modes
    print(f"roll subsidence  lambda = {m['roll'].eigenvalue.real:9.4f} 1/s, time constant "
          f"{m['roll'].time_constant:.4f} s")
    sp = m["spiral"]
    kind = "time to double" if not sp.stable else "time to half"
    print(f"spiral           lambda = {sp.eigenvalue.real:9.4f} 1/s, time constant "
          f"{sp.time_constant:.2f} s ({'un' if not sp.stable else ''}stable, {kind} "
          f"{sp.time_to_double_or_half:.1f} s)")
    dr = m["dutch_roll"]
    print(f"Dutch roll       lambda = {dr.eigenvalue.real:.4f} +- {abs(dr.eigenvalue.imag):.4f}i "
          f"1/s, damping {dr.damping:.3f}, natural frequency {dr.natural_frequency:.3f} rad/s, "
          f"period {dr.period:.3f} s, envelope time constant {dr.time_constant:.3f} s")
    print(f"steady roll rate per aileron (roll mode alone): "
          f"{base.roll_rate_per_aileron:.2f} rad/s per rad")
    print("\nSensitivity: each rate term (wing strips, fin) at 50% / 150%")
    print(f"  {'':10}{'roll tau s':>16}{'spiral lambda':>18}{'DR damping':>16}"
          f"{'DR period s':>16}{'p/da (deg/s)/deg':>20}")
    b = _row(base)
    print(f"  {'base':10}{b['roll_tau_s']:16.4f}{b['spiral_eig']:18.4f}"
          f"{b['dutch_damping']:16.3f}{b['dutch_period_s']:16.3f}"
          f"{b['roll_rate_per_deg_aileron_dps']:14.2f}")
    for key, reps in sens.items():
        r = {f: _row(x) for f, x in reps.items()}
        lo, hi = r[0.5], r[1.5]
        print(f"  {key + ' x0.5/1.5':14}{lo['roll_tau_s']:6.4f}/{hi['roll_tau_s']:6.4f}"
              f"{lo['spiral_eig']:9.4f}/{hi['spiral_eig']:8.4f}"
              f"{lo['dutch_damping']:8.3f}/{hi['dutch_damping']:7.3f}"
              f"{lo['dutch_period_s']:8.3f}/{hi['dutch_period_s']:7.3f}"
              f"{lo['roll_rate_per_deg_aileron_dps']:7.2f}/{hi['roll_rate_per_deg_aileron_dps']:6.2f}")
    for s, rep in ixz.items():
        r = _row(rep)
        print(f"  Ixz {s * IXZ_GUESS:+.3f}  roll tau {r['roll_tau_s']:.4f} s, spiral "
              f"{r['spiral_eig']:.4f} 1/s, DR damping {r['dutch_damping']:.3f}, period "
              f"{r['dutch_period_s']:.3f} s")


if __name__ == "__main__":
    sys.exit(run_tool(main))
