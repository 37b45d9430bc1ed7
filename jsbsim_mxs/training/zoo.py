"""rl-zoo3's hyperparameter file of presets A-G, derived from the presets."""

from __future__ import annotations

from .presets import PRESET_DIR, PRESETS, load_preset, preset_env_id
from .runconfig import RunConfig
from .schema import _SCHEMA

RL_ZOO3_FILE = PRESET_DIR / "rl_zoo3_ppo.yml"


def rl_zoo3_unsupported(cfg: RunConfig) -> list[str]:
    """The settings of `cfg` rl-zoo3's PPO cannot express (none: it has an rl-zoo3 entry)."""
    out = [] if cfg.algo == "PPO" else [f"train.algo = {cfg.algo!r}"]
    out += [f"policy.{k} = 'per_manoeuvre'" for k in ("critic", "actor")
            if cfg.policy[k] == "per_manoeuvre"]
    if cfg.train["advantage_norm"] == "per_manoeuvre":
        out.append("train.advantage_norm = 'per_manoeuvre'")
    if cfg.train["reward_scale"]:
        out.append("train.reward_scale")
    if cfg.train["grad_clip"] == "per_network":  # SB3's PPO clips the one global norm
        out.append("train.grad_clip = 'per_network'")
    if cfg.train["imitate"]:  # a pretraining of ours, before PPO
        out.append(f"train.imitate = {cfg.train['imitate']!r}")
    if isinstance(cfg.policy.get("log_std_init"), (list, tuple)):  # SB3 takes one value
        out.append("policy.log_std_init (one per action)")
    return out


def rl_zoo3_yaml() -> str:
    """rl-zoo3 hyperparameters for every preset it can express (PPO, network, budget, the
    linear learning-rate schedule, VecNormalize), as YAML; the others are named in comments."""
    lines = [
        "# rl-zoo3 hyperparameters of the presets, one entry per registered env id (the",
        "# presets rl-zoo3 cannot express are listed at the end). Generated from",
        "# jsbsim_mxs/presets/*.toml by `python tools/preset_files.py` (a test checks they",
        "# agree); the env settings are the ids' own kwargs. Use with (from any folder):",
        "#   python -m rl_zoo3.train --algo ppo --env jsbsim_mxs/RunE-v0 \\",
        "#       --gym-packages jsbsim_mxs \\",
        "#       -conf \"$(python -c 'import jsbsim_mxs.training.config as c; "
        "print(c.RL_ZOO3_FILE)')\"",
    ]
    skipped = []
    for name in PRESETS:
        cfg = load_preset(name)
        unsupported = rl_zoo3_unsupported(cfg)
        if unsupported:
            skipped.append(f"#   {preset_env_id(name)}: {', '.join(unsupported)}")
            continue
        layers = [cfg.policy["width"]] * cfg.policy["depth"]
        activation = {"tanh": "nn.Tanh", "relu": "nn.ReLU"}[cfg.policy["activation"]]
        extra = "".join(f", {k}={v!r}" for k, v in cfg.policy.items()
                        if k not in _SCHEMA["policy"])
        lines += ["", f"{preset_env_id(name)}:  # {cfg.description}",
                  f"  n_envs: {cfg.train['n_envs']}",
                  f"  n_timesteps: {cfg.train['timesteps']}",
                  "  policy: 'MlpPolicy'"]
        for key, value in cfg.ppo.items():
            if key == "learning_rate" and cfg.train["lr_schedule"] == "linear":
                value = f"lin_{value!r}"  # rl-zoo3's linear schedule, from value to 0
            lines.append(f"  {key}: {value!r}")
        if cfg.normalized:
            n = cfg.normalize
            lines.append(f"  normalize: \"dict(norm_obs={n['obs']}, norm_reward={n['reward']}, "
                         f"clip_obs={n['clip_obs']!r}, clip_reward={n['clip_reward']!r}, "
                         f"epsilon={n['epsilon']!r})\"")
        lines.append(f"  policy_kwargs: \"dict(net_arch=dict(pi={layers}, vf={layers}), "
                     f"activation_fn={activation}{extra})\"")
    if skipped:
        lines += ["", "# Not expressible in rl-zoo3 (train them with jsbsim-mxs train --preset "
                  "NAME):", *skipped]
    return "\n".join(lines) + "\n"
