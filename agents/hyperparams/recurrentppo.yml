# RecurrentPPO (sb3-contrib's PPO with an LSTM policy) hyperparameters, keyed by env id (RL
# Baselines3 Zoo's style; the Zoo names it ppo_lstm). The LSTM carries what one observation does
# not show: the plant of a randomised env, the sensors' noise and delay (spec §9).
SlewCrane-v0: &slewcrane
  n_envs: 16
  n_timesteps: !!float 2e6
  policy: MlpLstmPolicy
  normalize: {norm_obs: true, norm_reward: false}
  hold_load_init: true
  env_kwargs:                 # the training reward (see ppo.yml)
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  n_steps: 128
  batch_size: 512
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.0
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64], vf: [64]}
    lstm_hidden_size: 64
    activation_fn: tanh
    log_std_init: -1.0

# The blind start-up (spec §9): the plant drawn at each reset, realistic sensors (noise, one
# control period late); no plant measurement in the observation.
SlewCraneRandom-v0:
  <<: *slewcrane
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
    sensors: realistic

# The -v1 start-up (the aligned reward, spec §11), from scratch: the -v0 settings without the
# demonstration starts and the reward override, with PPO's learner's returns on -v1 (ppo.yml: whole
# episodes per rollout, Monte-Carlo advantages, the horizon terminal, gamma 0.999, entropy 0.01).
SlewCrane-v1: &v1
  <<: *slewcrane
  env_kwargs: {}
  demo_starts: null
  normalize: {norm_obs: true, norm_reward: true}
  horizon_terminal: true
  n_steps: 400
  batch_size: 1600
  gamma: 0.999
  gae_lambda: 1.0
  ent_coef: 0.01

SlewCraneRandom-v1:
  <<: *v1
  env_kwargs:
    sensors: realistic
