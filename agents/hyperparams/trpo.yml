# TRPO (sb3-contrib) hyperparameters, keyed by env id (RL Baselines3 Zoo's style).
SlewCrane-v0: &slewcrane
  n_envs: 16
  n_timesteps: !!float 4e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  hold_load_init: true
  env_kwargs:                 # the training reward (see ppo.yml)
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  demo_starts:                # as ppo.yml: half the episodes start on the swing-limited LP plan
    teacher: optimal
    fraction: 0.5
    teacher_kwargs: {limits: {command: 0.95, offset: 1.2, elastic: 200000.0}}
  n_steps: 256
  batch_size: 1024
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 1e-3
  target_kl: 0.01
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -1.0

SlewCraneRandom-v0:
  <<: *slewcrane

# The -v1 start-up (the aligned reward, spec §11), from scratch: the -v0 settings without the
# demonstration starts and the reward override, rewards normalised, and PPO's learner's returns
# (ppo.yml's -v1 entry: whole episodes per rollout, Monte-Carlo advantages, the horizon terminal for
# the learner, gamma 0.999; not tuned for TRPO beyond that).
SlewCrane-v1:
  <<: *slewcrane
  env_kwargs: {}
  demo_starts: null
  normalize: {norm_obs: true, norm_reward: true}
  horizon_terminal: true
  n_steps: 400
  batch_size: 1600
  gamma: 0.999
  gae_lambda: 1.0
