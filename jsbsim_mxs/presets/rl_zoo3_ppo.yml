# rl-zoo3 hyperparameters of the presets, one entry per registered env id (the
# presets rl-zoo3 cannot express are listed at the end). Generated from
# jsbsim_mxs/presets/*.toml by `python tools/preset_files.py` (a test checks they
# agree); the env settings are the ids' own kwargs. Use with (from any folder):
#   python -m rl_zoo3.train --algo ppo --env jsbsim_mxs/RunE-v0 \
#       --gym-packages jsbsim_mxs \
#       -conf "$(python -c 'import jsbsim_mxs.training.config as c; print(c.RL_ZOO3_FILE)')"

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

jsbsim_mxs/RunA-recipe-v0:  # Run A recipe: descent, target_kl 0.02, best evaluated model kept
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
  target_kl: 0.02
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunA-robust-v0:  # Run A-robust: descent within 30 m, outdoors (wind, turbulence, uncertain airframe, latency, sensor errors)
  n_envs: 8
  n_timesteps: 2000000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: 0.02
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunA-wind-v0:  # Run A-wind: descent, domain-randomised wind, gust, turbulence and start noise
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

jsbsim_mxs/RunB-fast-v0:  # Run B fast: descent through waypoints, eight envs, minibatch 256, observations normalised, learning rate 1e-3 falling linearly to 0, best evaluated model kept
  n_envs: 8
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 'lin_0.001'
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunB-recipe-v0:  # Run B recipe: descent through waypoints, learning rate falling to 0, best evaluated model kept
  n_envs: 1
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 'lin_0.0003'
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

jsbsim_mxs/RunC-fast-v0:  # Run C fast: hover, eight envs, minibatch 256, observations normalised, gae_lambda 0.99, learning rate 1e-3 falling linearly to 0, best evaluated model kept
  n_envs: 8
  n_timesteps: 750000
  policy: 'MlpPolicy'
  learning_rate: 'lin_0.001'
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.99
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunC-moderate-v0:  # Run C-moderate: transition to hover, trained in moderate turbulence only (a specialist)
  n_envs: 8
  n_timesteps: 2000000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.99
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunC-recipe-v0:  # Run C recipe: hover, gamma 0.999, best evaluated model kept, 750k steps
  n_envs: 1
  n_timesteps: 750000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 2048
  batch_size: 64
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunC-robust-v0:  # Run C-robust: transition to hover, outdoors (wind, turbulence, uncertain airframe, latency, sensor errors)
  n_envs: 8
  n_timesteps: 2000000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 0.99
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunC-wind-v0:  # Run C-wind: hover, domain-randomised wind, gust, turbulence and start noise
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

jsbsim_mxs/RunD-fast-v0:  # Run D fast: turnaround, eight envs, minibatch 256, observations normalised, learning rate 1e-3 falling linearly to 0
  n_envs: 8
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 'lin_0.001'
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunD-recipe-v0:  # Run D recipe: turnaround, learning rate falling linearly to 0
  n_envs: 1
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 'lin_0.0003'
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

jsbsim_mxs/RunE-fast-v0:  # Run E-fast: climb within 30 m, eight envs, minibatch 256
  n_envs: 8
  n_timesteps: 250000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunE-recipe-v0:  # Run E recipe: climb, eight envs, minibatch 256, observations normalised
  n_envs: 8
  n_timesteps: 500000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunE-robust-v0:  # Run E-robust: climb within 30 m, outdoors (wind, turbulence, uncertain airframe, latency, sensor errors)
  n_envs: 8
  n_timesteps: 1000000
  policy: 'MlpPolicy'
  learning_rate: 0.0003
  n_steps: 256
  batch_size: 256
  n_epochs: 10
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  normalize: "dict(norm_obs=True, norm_reward=False, clip_obs=10.0, clip_reward=10.0, epsilon=1e-08)"
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh)"

jsbsim_mxs/RunE-wind-v0:  # Run E-wind: climb within 30 m, domain-randomised wind, gust, turbulence and start noise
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

jsbsim_mxs/RunRoll-v0:  # Roll: an aileron roll through 360 degrees inside a 10 m box (6-DoF)
  n_envs: 1
  n_timesteps: 300000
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

jsbsim_mxs/RunRoll-recipe-v0:  # Roll recipe: the aileron roll with gSDE exploration and squashed actions
  n_envs: 1
  n_timesteps: 300000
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
  use_sde: True
  sde_sample_freq: 4
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-2.0, squash_output=True)"

jsbsim_mxs/RunSpin-v0:  # Spin: recovery from the developed spin, white exploration noise, air data (not yet a recipe)
  n_envs: 8
  n_timesteps: 800000
  policy: 'MlpPolicy'
  learning_rate: 'lin_0.0003'
  n_steps: 256
  batch_size: 128
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  policy_kwargs: "dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-3.0)"

# Not expressible in rl-zoo3 (train them with jsbsim-mxs train --preset NAME):
#   jsbsim_mxs/RunF-fast-v0: policy.critic = 'per_manoeuvre', policy.actor = 'per_manoeuvre', train.advantage_norm = 'per_manoeuvre', train.grad_clip = 'per_network'
#   jsbsim_mxs/RunF-recipe-v0: policy.critic = 'per_manoeuvre', policy.actor = 'per_manoeuvre', train.advantage_norm = 'per_manoeuvre'
#   jsbsim_mxs/RunG-fast-v0: policy.critic = 'per_manoeuvre', train.advantage_norm = 'per_manoeuvre'
#   jsbsim_mxs/RunG-recipe-v0: policy.critic = 'per_manoeuvre', train.advantage_norm = 'per_manoeuvre'
#   jsbsim_mxs/RunSpin-imitate-v0: train.grad_clip = 'per_network', train.imitate = 'standard_recovery', policy.log_std_init (one per action)
#   jsbsim_mxs/RunSpin-recipe-v0: train.grad_clip = 'per_network', train.imitate = 'powered_recovery', policy.log_std_init (one per action)
