"""A short soak of the env (`python -m jsbsim_mxs.envs.soak`) in a subprocess: no exceptions,
all finite."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_soak_20000_steps_is_clean():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT), env.get("PYTHONPATH")]))
    proc = subprocess.run(
        [sys.executable, "-m", "jsbsim_mxs.envs.soak", "--steps", "20000", "--seed", "0"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=300,
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert lines, f"no JSON summary (rc {proc.returncode}):\n{proc.stdout}\n{proc.stderr[-4000:]}"
    summary = json.loads(lines[-1])
    detail = f"{summary}\nstderr:\n{proc.stderr[-4000:]}"
    assert summary["steps"] == 20000, detail
    assert summary["exceptions"] == 0, detail
    assert summary["nonfinite_obs"] == 0, detail
    assert summary["nonfinite_reward"] == 0, detail
    assert summary["episodes"] > 20, detail  # it really cycled through resets and configs
    assert summary["linking_starts"] > 0 and summary["wild_actions"] > 0, detail
    assert summary["refused_starts"] > 0 and summary["accepted_bad_starts"] == 0, detail
    assert proc.returncode == 0, detail
