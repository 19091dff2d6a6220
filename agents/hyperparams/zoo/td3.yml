# RL Baselines3 Zoo hyperparameters for td3, generated from agents/hyperparams/td3.yml by
# `python -m agents.zoo` (do not edit; a test checks it is up to date). Use:
#   python -m rl_zoo3.train --algo td3 --env SlewCrane-v0 --gym-packages crane_env -conf "$(python -m agents.zoo path td3)"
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
  n_timesteps: 350000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  learning_rate: 0.001
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: dict(net_arch=[128, 128])
SlewCraneRandom-v0:
  n_envs: 4
  n_timesteps: 350000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  learning_rate: 0.001
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: dict(net_arch=[128, 128])
SlewCrane-v1:
  n_envs: 4
  n_timesteps: 350000.0
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  env_kwargs: {}
  learning_rate: 0.001
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  noise_type: normal
  noise_std: 0.1
  policy_kwargs: dict(net_arch=[128, 128])
