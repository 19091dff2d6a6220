algo: ppo
env_id: SlewCrane-v0
source: 'python train.py --algo ppo (seed 0, defaults): runs/ppo_SlewCrane-v0_0/best_model.zip'
best_eval:
  timesteps: 2400000.0
  usable_fraction: 1.0
  time_to_usable: 5.235
  residual_offset: 0.0011073625594160141
  mean_reward: 293.7363586425781
training_wall_time_s: 973.8866753439997
training_steps: 5001216
config:
  algo: ppo
  env_id: SlewCrane-v0
  seed: 0
  n_timesteps: 5000000
  n_envs: 16
  vec_env: native
  device: cpu
  eval_freq: 100000
  eval_episodes: 1
  eval_horizon: 40.0
  save_freq: 1000000
  torch_threads: 1
  resumed_from: null
  hyperparams:
    n_envs: 16
    n_timesteps: 5000000.0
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
    demo_starts:
      teacher: optimal
      fraction: 0.5
      teacher_kwargs:
        limits:
          command: 0.95
          offset: 1.2
          elastic: 200000.0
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
