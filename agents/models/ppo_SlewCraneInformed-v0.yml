algo: ppo
env_id: SlewCraneInformed-v0
source: '''python train.py --algo ppo --env SlewCraneInformed-v0 --seed 0 --eval-freq
  250000 --hyperparams frame_stack:4 -n 8000000 (the default configuration since,
  with the evaluation every 250 k steps)'': runs/r3_SlewCraneInformed-v0_0/best_model.zip'
note: 'does not meet issue 13''s bars: docs/robust.md, bench/results_robust.json'
best_eval:
  timesteps: 2500000.0
  usable_fraction: 1.0
  within_target: 0.125
  beats_direct: 1.25
  time_to_usable: 8.64375
  residual_offset: 0.009803238747933811
  mean_reward: 200.1713409423828
training_wall_time_s: 1373.2851107489996
training_steps: 8003584
config:
  algo: ppo
  env_id: SlewCraneInformed-v0
  seed: 0
  n_timesteps: 8000000
  n_envs: 16
  vec_env: native
  device: cpu
  eval_freq: 250000
  eval_episodes: 8
  eval_horizon: 40.0
  save_freq: 1000000
  torch_threads: 1
  tensorboard: null
  resumed_from: null
  hyperparams:
    n_envs: 16
    n_timesteps: 10000000
    policy: MlpPolicy
    normalize:
      norm_obs: true
      norm_reward: false
    hold_load_init: true
    env_kwargs:
      reward_config:
        w_speed_lin: 0.5
        w_oscillation_lin: 1.0
        cost_cap: 2.0
        bonus_usable: 3.0
        w_torque_reserve: 1.0
      sensors: realistic
    demo_starts:
      teacher: optimal
      fraction: 0.5
      teacher_kwargs:
        limits:
          command: 0.95
          offset: 1.2
          elastic: 200000.0
      plants: 16
    n_steps: 256
    batch_size: 1024
    n_epochs: 10
    gamma: 0.995
    gae_lambda: 0.95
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
    frame_stack: 4
