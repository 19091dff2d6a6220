algo: ppo
env_id: SlewCraneStop-v0
source: '''python train.py --algo ppo --env SlewCraneStop-v0 --seed 0'' (the default:
  a residual policy on tracking with the smoothest 4.8 s stop, 1 M steps): runs/ppo_SlewCraneStop-v0_0/best_model.zip'
note: 'its best model is from the critic warm-up: exactly its base (tracking on the
  smoothest 4.8 s plan); nominal plant: usable after 4.54 s (1.23x the LP limit 3.70
  s), beats the direct stop on every yardstick the issue names; bench/results_tasks.json'
best_eval:
  timesteps: 100000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 10.0
  time_to_usable: 4.545
  residual_offset: 1.9778782778256954e-09
  mean_reward: 318.32208251953125
training_wall_time_s: 108.17764067000098
training_steps: 1003520
config:
  algo: ppo
  env_id: SlewCraneStop-v0
  seed: 0
  n_timesteps: 1000000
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
        cost_cap: 3.0
        bonus_usable: 3.0
        w_torque_rate: 10.0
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
    residual:
      base: tracking
      base_kwargs:
        limits:
          duration: 4.8
      scale: 0.5
      warmup: 250000
