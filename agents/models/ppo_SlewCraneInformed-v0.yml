algo: ppo
env_id: SlewCraneInformed-v0
source: '''python train.py --algo ppo --env SlewCraneInformed-v0 --seed 0'' (the default:
  a residual policy on the robust design, zero-initialised, 1 M steps): runs/robust_SlewCraneInformed-v0_0/best_model.zip'
note: 'its best model is from the critic warm-up: exactly its base, the robust design;
  100 held-out plants, realistic sensors: median 1.08, p90 1.48, usable 100 % (= robust);
  does not beat robust (issue 13''s bar); bench/results_robust_SlewCraneInformed-v0.json'
best_eval:
  timesteps: 100000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 9.0
  time_to_usable: 4.559375
  residual_offset: 0.003007427158175005
  mean_reward: 303.07843017578125
training_wall_time_s: 1561.9625767969992
training_steps: 1003520
config:
  algo: ppo
  env_id: SlewCraneInformed-v0
  seed: 0
  n_timesteps: 1000000
  n_envs: 16
  vec_env: native
  device: cpu
  eval_freq: 100000
  eval_episodes: 8
  eval_horizon: 40.0
  save_freq: 1000000
  torch_threads: 1
  tensorboard: null
  resumed_from: null
  hyperparams:
    n_envs: 16
    n_timesteps: 1000000
    policy: MlpPolicy
    normalize:
      norm_obs: true
      norm_reward: false
    hold_load_init: false
    env_kwargs:
      reward_config:
        w_speed_lin: 0.5
        w_oscillation_lin: 1.0
        cost_cap: 2.0
        bonus_usable: 3.0
      sensors: realistic
    demo_starts: null
    n_steps: 256
    batch_size: 1024
    n_epochs: 10
    gamma: 0.995
    gae_lambda: 0.95
    learning_rate: 3.0e-05
    clip_range: 0.2
    ent_coef: 0.0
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
      log_std_init: -2.3
    frame_stack: 4
    residual:
      base: robust
      scale: 0.5
      warmup: 250000
