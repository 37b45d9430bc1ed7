"""Stage 6, hyperparameter sweeps (`jsbsim-mxs sweep`): sweep files and trial bookkeeping
(`sweep`), running trials with Ray Tune (`sweep_run`) in child processes (`sweep_child`), the
report (`sweep_report`) and the subcommand (`sweep_cli`). It may import the earlier stages
(`aero` ... `training`) and the top-level helpers; Ray is imported only when a sweep runs. One
exception, left as it was: `sweep_child` runs `jsbsim_mxs.cli.main` in the trial's process.
The sweep files themselves are data, in `jsbsim_mxs/sweeps/`.
"""
