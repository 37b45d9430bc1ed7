"""Write the files derived from the presets: rl-zoo3's hyperparameters and the registered ids.

The presets (jsbsim_mxs/presets/*.toml) are the source; jsbsim_mxs/presets/rl_zoo3_ppo.yml
(rl-zoo3's hyperparameters of presets A-G) and jsbsim_mxs/presets/env_ids.json (the ids the
package registers on import, with their kwargs) are derived from them, and tests/test_zoo.py
fails when they disagree. Usage:

    python tools/preset_files.py [--check]
"""

from __future__ import annotations

import argparse
import sys

from jsbsim_mxs.files import write_atomic
from jsbsim_mxs.training.config import ENV_IDS_FILE, RL_ZOO3_FILE, env_ids_json, rl_zoo3_yaml
from jsbsim_mxs.usage import run_tool


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if a file is stale")
    args = ap.parse_args()
    stale = 0
    for path, text in ((RL_ZOO3_FILE, rl_zoo3_yaml()), (ENV_IDS_FILE, env_ids_json())):
        current = path.read_text(encoding="utf-8") if path.is_file() else None
        if current == text:
            print(f"up to date: {path}")
        elif args.check:
            print(f"stale: {path} (run python tools/preset_files.py)", file=sys.stderr)
            stale = 1
        else:
            write_atomic(path, text)
            print(f"wrote {path}")
    return stale


if __name__ == "__main__":
    sys.exit(run_tool(main))
