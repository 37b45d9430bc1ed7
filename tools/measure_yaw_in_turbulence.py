"""How far the longitudinal aircraft (MXS-v0) turns out of its plane in turbulence.

MXS-v0 has no lateral aerodynamics, so nothing holds its heading, while JSBSim's Dryden
turbulence has side and yaw components. By default it flies planar in turbulence
(`Simulator(planar=True)`: the air moves sideways with it, so it cannot sideslip); `--free`
flies it as it did before that default (FLIGHTS_REVISION 1), sideslipping and yawing. For a
shipped controller, 20 seeded episodes at a Dryden severity (30 m) from its own start, the
largest heading change and |sideslip| of each; the medians and maxima are printed. Near a
vertical attitude (the hover, or a pitch through 90 deg) heading and sideslip are ill-defined
(the Euler heading flips by 180 deg), so read those with care. Usage:

    python tools/measure_yaw_in_turbulence.py C-recipe moderate [--episodes 20] [--free]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from jsbsim_mxs.policy import PRETRAINED_DIR, load_pretrained
from jsbsim_mxs.training.config import load_config
from jsbsim_mxs.usage import run_tool


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("name", help="a shipped controller (jsbsim-mxs pretrained)")
    ap.add_argument("severity", choices=["light", "moderate", "severe"])
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--free", action="store_true",
                    help="not planar: let the side gusts sideslip and yaw it (the old flights)")
    args = ap.parse_args()
    policy = load_pretrained(args.name)
    cfg = load_config(PRETRAINED_DIR / args.name / "config.toml")
    kwargs = {k: v for k, v in cfg.env_kwargs().items()
              if k not in ("wind_randomisation", "airspeed_noise", "alpha_noise", "condition")}
    kwargs["wind"] = {"turbulence": {"model": "dryden", "severity": args.severity,
                                     "height": 30.0}}
    env = cfg.env_class()(**kwargs)
    env.sim.planar = not args.free
    rows = []
    for seed in range(args.episodes):
        obs, _ = env.reset(seed=seed)
        psi0, turn, beta, steps = env.sim.fdm["attitude/psi-deg"], 0.0, 0.0, 0
        while True:
            obs, _, term, trunc, info = env.step(policy.act(obs))
            steps += 1
            turn = max(turn, abs((env.sim.fdm["attitude/psi-deg"] - psi0 + 180) % 360 - 180))
            beta = max(beta, abs(env.sim.fdm["aero/beta-deg"]))
            if term or trunc:
                break
        rows.append((steps, turn, beta, info["success"]))
    a = np.array(rows, float)
    how = "free (not planar)" if args.free else "planar"
    print(f"{args.name}, {args.severity} turbulence, {how}, {args.episodes} episodes: steps median "
          f"{np.median(a[:, 0]):.0f}; heading change median {np.median(a[:, 1]):.1f} deg, max "
          f"{a[:, 1].max():.1f}; |sideslip| median {np.median(a[:, 2]):.1f} deg, max "
          f"{a[:, 2].max():.1f}; success {a[:, 3].mean():.0%}")
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
