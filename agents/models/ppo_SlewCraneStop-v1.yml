algo: ppo
env_id: SlewCraneStop-v1
source: 'python train.py --algo ppo --env SlewCraneStop-v1 --seed 2, from scratch
  (the default: 14 M steps; two trainings at once on 2 cores, 13 min 49 s with the
  final evaluation); the median of seeds 0 / 1 / 2 by the final evaluation (1.30 /
  1.25 / 1.27x); best model at 12.5 M steps, 4.685 s = 1.27x the LP limit'
best_eval:
  timesteps: 12500000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 9.0
  time_to_usable: 4.6850000000000005
  residual_offset: 0.0031946044462265177
  mean_reward: -4.700015544891357
  ratio: 1.2662162162162163
  wall_time_s: 732.797300834
training_wall_time_s: 822.1144498579997
training_steps: 14003200
config:
  algo: ppo
  env_id: SlewCraneStop-v1
  seed: 2
  n_timesteps: 14000000
  n_envs: 16
  vec_env: native
  device: cpu
  eval_freq: 100000
  eval_episodes: 1
  eval_horizon: 40.0
  save_freq: 1000000
  torch_threads: 1
  tensorboard: null
  resumed_from: null
  hyperparams:
    n_envs: 16
    n_timesteps: 5000000
    policy: MlpPolicy
    normalize:
      norm_obs: true
      norm_reward: true
    hold_load_init: true
    horizon_terminal: true
    n_steps: 400
    batch_size: 1600
    n_epochs: 10
    gamma: 0.999
    gae_lambda: 1.0
    learning_rate: 0.0003
    clip_range: 0.2
    ent_coef: 0.01
    max_grad_norm: 0.5
    policy_kwargs:
      net_arch:
        pi:
        - 64
        - 64
        vf:
        - 64
        - 64
      activation_fn: tanh
      log_std_init: -1.0
