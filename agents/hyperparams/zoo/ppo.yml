# RL Baselines3 Zoo hyperparameters for ppo, generated from agents/hyperparams/ppo.yml by
# `python -m agents.zoo` (do not edit; a test checks it is up to date). Use:
#   python -m rl_zoo3.train --algo ppo --env SlewCrane-v0 --gym-packages crane_env -conf "$(python -m agents.zoo path ppo)"
# (`python -m agents.zoo path ALGO` prints this file's installed path: it runs from any folder)
# Dropped (train.py only), and so lost under the Zoo:
#   hold_load_init: the fresh policy's mean action does not start at the torque that holds the load (spec §6)
#   demo_starts: every training episode starts from rest (none part-way through the LP plan)
#   kickstart: no imitation of a baseline before RL
#   horizon_terminal: SB3's bootstrap gamma V(s_T) at the horizon stays (the aligned reward settles it)
#   segment_terminal: a return runs on past a segment's end into the next set-point's draw
# The Zoo also selects its best model by the evaluation reward, not by train.py's yardsticks.
# Left out (train.py only):
#   SlewCraneRandom-v0: a residual policy on a classical baseline (agents/residual.py)
#   SlewCraneInformed-v0: a residual policy on a classical baseline (agents/residual.py)
#   SlewCraneStop-v0: a residual policy on a classical baseline (agents/residual.py)
#   SlewCraneStopInformed-v0: a residual policy on a classical baseline (agents/residual.py)
#   SlewCraneMove-v0: a residual policy on a classical baseline (agents/residual.py)
#   SlewCraneMoveRandom-v0: a residual policy on a classical baseline (agents/residual.py)
SlewCrane-v1:
  n_envs: 16
  n_timesteps: 5000000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 400
  batch_size: 1600
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 1.0
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)
SlewCraneStop-v1:
  n_envs: 16
  n_timesteps: 14000000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 400
  batch_size: 1600
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 1.0
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)
SlewCraneRandom-v1:
  n_envs: 16
  n_timesteps: 5000000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 400
  batch_size: 1600
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 1.0
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)
  env_kwargs: {sensors: realistic}
SlewCraneMove-v1:
  n_envs: 16
  n_timesteps: 15000000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 1200
  batch_size: 4800
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 1.0
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)
SlewCraneManual-v0:
  n_envs: 16
  n_timesteps: 10000000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  n_steps: 1500
  batch_size: 2000
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 1.0
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)
SlewCrane-v0:
  n_envs: 16
  n_timesteps: 5000000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)
SlewCraneStopRandom-v0:
  n_envs: 16
  n_timesteps: 5000000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 3.0, bonus_usable: 3.0, w_torque_reserve: 1.0, w_torque_rate: 10.0}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: 0.0003
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs: dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), activation_fn=nn.Tanh, log_std_init=-1.0)
