"""Ship a trained run's controller as package data: jsbsim_mxs/pretrained/NAME/.

Exports the actor (policy.npz + policy.json, numpy runtime, no torch), copies the run's
config.toml, evaluates it over --episodes seeds per manoeuvre and records that and seed 0's
flight (end reason, steps, terminal reward) in provenance.json, which tests/test_pretrained.py
flies again. Usage:

    python tools/ship_pretrained.py runs/A-recipe-s3 A-recipe --best [--episodes 20]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from jsbsim_mxs.deploy.export import ExportError
from jsbsim_mxs.deploy.pretrained import PretrainedError, provenance, ship
from jsbsim_mxs.training.runs import RunError
from jsbsim_mxs.usage import run_tool


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="a trained run folder")
    ap.add_argument("name", help="the shipped name (letters, digits, _ and -)")
    ap.add_argument("--best", action="store_true", help="ship best_model.zip, not model.zip")
    ap.add_argument("--episodes", type=int, default=20, help="evaluation seeds (20)")
    args = ap.parse_args()
    try:
        folder = ship(Path(args.run), args.name, best=args.best, episodes=args.episodes)
    except (PretrainedError, ExportError, RunError) as exc:
        print(f"ship_pretrained: error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {folder}: " + json.dumps(provenance(args.name)["evaluation"]))
    return 0


if __name__ == "__main__":
    sys.exit(run_tool(main))
