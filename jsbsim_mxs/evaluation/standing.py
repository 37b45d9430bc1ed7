"""Where a freshly trained run E stands against docs/RESULTS.md: `make run`'s last line.

    python -m jsbsim_mxs.evaluation.standing RUN

On the reproducible kernels (`train.reproducible`, the default) seed 0 of the published preset
must give RESULTS' reproducible-kernel number to the last digit on any x86 machine; on the
machine's own kernels (or another seed) the result is placed in the published seeds' spread.
The numbers below are RESULTS' (tests/test_standing.py checks they agree with it).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

# docs/RESULTS.md, Run E: terminal rewards of the published seeds, trained on the reference
# machine's own kernels.
PUBLISHED_E = {0: 27.185, 1: 24.678, 2: 28.587}
# docs/RESULTS.md, "Reproducible anywhere": seed 0 on the reproducible kernels.
REPRODUCIBLE_E = {0: 28.038}
DIGITS = 3  # RESULTS prints terminal rewards to 3 decimals


def standing(run: Path) -> str:
    """One line: the run's terminal reward and how it compares with RESULTS."""
    from ..training import runs
    from ..training.config import load_preset
    from ..training.train import whole_rollouts

    run = Path(run)
    cfg = runs.load_config(run)
    meta = runs.read_metadata(run)
    summary = _summary(run)
    climb = summary.get("manoeuvres", {}).get("climb") if summary else None
    if cfg.env["manoeuvre"] != "climb" or climb is None:
        return f"{run}: not a climb run with an evaluation (eval/summary.json); nothing to compare"
    got = round(float(climb["terminal_reward_mean"]), DIGITS)
    ok = "passes" if climb["success_rate"] >= 1.0 else "fails"
    seed = int(cfg.train["seed"])
    preset = load_preset("E")
    # The published preset, whatever the seed (the trainer rounds the steps to whole rollouts).
    published = cfg == preset.with_overrides({
        "train.seed": seed, "train.timesteps": whole_rollouts(preset.train["timesteps"], preset)})
    low, high = min(PUBLISHED_E.values()), max(PUBLISHED_E.values())
    spread = (f"the published seeds' spread {low:.3f}-{high:.3f}" if low <= got <= high else
              f"outside the published seeds' spread {low:.3f}-{high:.3f}")
    head = f"{run}: terminal reward {got:.3f} ({ok} the success test)"
    reproducible = bool((meta.get("kernels") or {}).get("reproducible"))
    if published and reproducible and seed in REPRODUCIBLE_E:
        ref = REPRODUCIBLE_E[seed]
        if got == ref:
            return f"{head}: the same number as docs/RESULTS.md on the reproducible kernels"
        return (f"{head}: docs/RESULTS.md has {ref:.3f} on the reproducible kernels; this "
                f"differs, so something other than the CPU changed (versions in "
                f"metadata.json), and it is {spread}")
    kernels = "the reproducible kernels" if reproducible else "this machine's own kernels"
    return f"{head} on {kernels}, seed {seed}: {spread}"


def _summary(run: Path) -> dict[str, Any] | None:
    try:
        return json.loads((run / "eval" / "summary.json").read_text())
    except (OSError, ValueError):
        return None


def main(argv: list[str] | None = None) -> int:
    from ..training.runs import RunError

    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m jsbsim_mxs.evaluation.standing RUN", file=sys.stderr)
        return 2
    try:
        print(standing(Path(args[0])))
    except RunError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
