algo: ppo
env_id: SlewCraneStop-v0
source: 'python train.py --algo ppo --env SlewCraneStop-v0 (seed 0, defaults): runs/ppo_SlewCraneStop-v0_0/best_model.zip'
best_eval:
  timesteps: 2800000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 10.0
  time_to_usable: 4.8100000000000005
  residual_offset: 0.0020312020382662332
  mean_reward: 312.58599853515625
training_wall_time_s: 495.5510049190002
training_steps: 5001216
config:
  algo: ppo
  env_id: SlewCraneStop-v0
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
        cost_cap: 3.0
        bonus_usable: 3.0
        w_torque_reserve: 1.0
        w_torque_rate: 10.0
    demo_starts:
      teacher: optimal
      fraction: 0.5
      teacher_kwargs:
        limits:
          duration: 5.0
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
