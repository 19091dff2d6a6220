# SAC hyperparameters, keyed by env id (RL Baselines3 Zoo's style).
SlewCrane-v0: &slewcrane
  n_envs: 4
  n_timesteps: !!float 2.2e5
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  hold_load_init: true
  env_kwargs:                 # the training reward (see ppo.yml)
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  demo_starts:                # as ppo.yml: half the episodes start on the swing-limited LP plan
    teacher: optimal
    fraction: 0.5
    teacher_kwargs: {limits: {command: 0.95, offset: 1.2, elastic: 200000.0}}
  learning_rate: !!float 7.3e-4
  buffer_size: 300000
  batch_size: 256
  gamma: 0.995
  tau: 0.01
  train_freq: 8
  gradient_steps: 8
  learning_starts: 2000
  policy_kwargs:
    net_arch: [128, 128]

SlewCraneRandom-v0:
  <<: *slewcrane

# The stop and the 90-degree move (spec §8) from scratch (bench/bench_algorithms.py): the start-up's
# configuration on the env's own reward, every episode from the env's own start (no hold-load bias:
# the stop starts at speed, the move's torque to hold differs with the phase).
SlewCraneStop-v0: &stop
  <<: *slewcrane
  hold_load_init: false
  demo_starts: null
  env_kwargs: {}

SlewCraneMove-v0:
  <<: *stop

# The -v1 start-up (the aligned reward, spec §11), from scratch: the -v0 settings without the
# demonstration starts and the reward override, rewards normalised (not tuned for -v1 yet).
SlewCrane-v1:
  <<: *slewcrane
  env_kwargs: {}
  demo_starts: null
  normalize: {norm_obs: true, norm_reward: true}

SlewCraneStop-v1:
  <<: *slewcrane
  env_kwargs: {}
  demo_starts: null
  normalize: {norm_obs: true, norm_reward: true}

SlewCraneMove-v1:
  <<: *slewcrane
  env_kwargs: {}
  demo_starts: null
  normalize: {norm_obs: true, norm_reward: true}
  gamma: 0.998
