algo: ppo
env_id: SlewCraneInformed-v0
source: '''python train.py --algo ppo --env SlewCraneInformed-v0 --seed 0'' (the default: a residual policy
  on the adaptive design, zero-initialised, 500 k steps): runs/robust_SlewCraneInformed-v0_0/best_model.zip'
note: 'its best model is from the end of the critic warm-up (200 k steps): exactly its base, the adaptive
  design from the measured plant; 100 held-out plants, realistic sensors: median 0.985, p90 1.015, usable
  100 % (= adaptive); nominal plant, ideal sensors 1.008x; seed 1 (not shipped: seed 0 is the convention)
  is below adaptive by 0.02 % (median) and 0.6 % (p90); bench/results_robust_SlewCraneInformed-v0.json'
best_eval:
  timesteps: 200000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 8.375
  time_to_usable: 4.084375
  residual_offset: 0.00300374163189569
  mean_reward: 312.49737548828125
training_wall_time_s: 1620.2624279630004
training_steps: 503808
config:
  algo: ppo
  env_id: SlewCraneInformed-v0
  seed: 0
  n_timesteps: 500000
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
    n_timesteps: 500000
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
      base: adaptive
      scale: 0.5
      warmup: 200000
