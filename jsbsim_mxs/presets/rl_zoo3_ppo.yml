# rl-zoo3 hyperparameters of the paper's runs A-G, one entry per registered env id.
# Generated from jsbsim_mxs/presets/*.toml by `python tools/rl_zoo3_yaml.py` (a test
# checks they agree); the env settings are the ids' own kwargs. Use with:
#   python -m rl_zoo3.train --algo ppo --env jsbsim_mxs/RunE-v0 \
#       --gym-packages jsbsim_mxs -conf jsbsim_mxs/presets/rl_zoo3_ppo.yml

jsbsim_mxs/RunA-v0:  # Run A: descent
  n_envs: 1
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunB-v0:  # Run B: descent through waypoints (10, -2) and (30, 5)
  n_envs: 1
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunC-v0:  # Run C: hover
  n_envs: 1
  n_timesteps: 1500000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunD-v0:  # Run D: turnaround
  n_envs: 1
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunE-v0:  # Run E: climb within 30 m
  n_envs: 1
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunF-v0:  # Run F: hover + descent, one network
  n_envs: 1
  n_timesteps: 1000000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64, 64], vf=[64, 64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunG-v0:  # Run G: hover + descent, one network, pitch penalty and start noise
  n_envs: 1
  n_timesteps: 1000000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64, 64], vf=[64, 64, 64]), activation_fn=nn.Tanh)"
