"""Stage 7, judging trained runs: `evaluate` (episodes, metrics, trajectories), `robustness`
(the disturbance ladder), `lockstep` (a batch-invariant deterministic policy for it) and `bench`
(simulator and env speed). It may import the earlier stages (`aero` ... `tune`) and the top-level
helpers.
"""
