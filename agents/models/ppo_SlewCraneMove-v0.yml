algo: ppo
env_id: SlewCraneMove-v0
source: '''python train.py --algo ppo --env SlewCraneMove-v0 --seed 0'' (the default:
  a residual policy on tracking with the free_ends 12 s plan per target, 1 M steps):
  runs/ppo_SlewCraneMove-v0_0/best_model.zip'
note: 'its best model is from the critic warm-up: exactly its base; nominal plant:
  usable after 7.69 / 20.12 / 36.73 s at 30 / 90 / 180 degrees (0.97 / 0.99 / 1.00x
  the LP limit), peak speed 1.001 omega*, no residual sway; bench/results_tasks.json'
best_eval:
  timesteps: 200000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 9.0
  time_to_usable: 21.511666666666667
  residual_offset: 1.1648382258755419e-08
  mean_reward: 797.14453125
training_wall_time_s: 413.3498990139997
training_steps: 1007616
config:
  algo: ppo
  env_id: SlewCraneMove-v0
  seed: 0
  n_timesteps: 1000000
  n_envs: 16
  vec_env: native
  device: cpu
  eval_freq: 100000
  eval_episodes: 1
  eval_horizon: 60.0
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
        w_position_log: 1.0
        w_position_lin: 0.3
        w_oscillation_lin: 1.0
        w_overspeed: 10.0
        cost_cap: 3.0
        bonus_usable: 3.0
      overspeed_trip: 0.02
    demo_starts: null
    n_steps: 512
    batch_size: 1024
    n_epochs: 10
    gamma: 0.998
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
    residual:
      base: tracking
      base_kwargs:
        limits:
          free_ends: 12.0
      scale: 0.5
      warmup: 250000
