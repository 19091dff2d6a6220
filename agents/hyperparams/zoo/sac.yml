# RL Baselines3 Zoo hyperparameters for sac, generated from agents/hyperparams/sac.yml by
# `python -m agents.zoo` (do not edit; a test checks it is up to date). Use:
#   python -m rl_zoo3.train --algo sac --env SlewCrane-v0 --gym-packages crane_env -conf "$(python -m agents.zoo path sac)"
# (`python -m agents.zoo path ALGO` prints this file's installed path: it runs from any folder)
# Dropped (train.py only), and so lost under the Zoo:
#   hold_load_init: the fresh policy's mean action does not start at the torque that holds the load (spec §6)
#   demo_starts: every training episode starts from rest (none part-way through the LP plan)
#   kickstart: no imitation of a baseline before RL
#   horizon_terminal: SB3's bootstrap gamma V(s_T) at the horizon stays (the aligned reward settles it)
#   segment_terminal: a return runs on past a segment's end into the next set-point's draw
# The Zoo also selects its best model by the evaluation reward, not by train.py's yardsticks.
SlewCrane-v0:
  n_envs: 4
  n_timesteps: 220000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs: dict(net_arch=[128, 128])
SlewCraneRandom-v0:
  n_envs: 4
  n_timesteps: 220000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs: dict(net_arch=[128, 128])
SlewCraneStop-v0:
  n_envs: 4
  n_timesteps: 220000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs: {}
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs: dict(net_arch=[128, 128])
SlewCraneMove-v0:
  n_envs: 4
  n_timesteps: 220000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs: {}
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs: dict(net_arch=[128, 128])
SlewCrane-v1:
  n_envs: 4
  n_timesteps: 220000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs: {}
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs: dict(net_arch=[128, 128])
SlewCraneStop-v1:
  n_envs: 4
  n_timesteps: 220000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs: {}
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs: dict(net_arch=[128, 128])
SlewCraneMove-v1:
  n_envs: 4
  n_timesteps: 220000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs: {}
  learning_rate: 0.00073
  buffer_size: 300000
  batch_size: 256
  gamma: 0.998
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs: dict(net_arch=[128, 128])
