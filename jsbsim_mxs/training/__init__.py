"""Stage 5, training: run configs and presets (`config`), the SB3 trainers and their keywords
(`algorithms`), observation normalisation (`normalize`), the run folder (`runs`) and the training
loop (`train`). It may import `aero`, `flight`, `plots`, `envs` and the top-level helpers. SB3
and torch are imported only when a run needs them, so importing this package stays light.
"""
