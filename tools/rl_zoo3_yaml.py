"""Write jsbsim_mxs/presets/rl_zoo3_ppo.yml, rl-zoo3's hyperparameters of presets A-G.

The presets (jsbsim_mxs/presets/*.toml) are the source; this file is derived from them, and
tests/test_zoo.py fails when the two disagree. Usage:

    python tools/rl_zoo3_yaml.py [--check]
"""

from __future__ import annotations

import argparse
import sys

from jsbsim_mxs.files import write_atomic
from jsbsim_mxs.training.config import RL_ZOO3_FILE, rl_zoo3_yaml


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if the file is stale")
    args = ap.parse_args()
    text = rl_zoo3_yaml()
    current = RL_ZOO3_FILE.read_text(encoding="utf-8") if RL_ZOO3_FILE.is_file() else None
    if args.check:
        if current != text:
            print(f"stale: {RL_ZOO3_FILE} (run python tools/rl_zoo3_yaml.py)", file=sys.stderr)
            return 1
        print(f"up to date: {RL_ZOO3_FILE}")
        return 0
    if current == text:
        print(f"unchanged {RL_ZOO3_FILE}")
    else:
        write_atomic(RL_ZOO3_FILE, text)
        print(f"wrote {RL_ZOO3_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
