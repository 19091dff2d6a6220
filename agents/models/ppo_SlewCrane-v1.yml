algo: ppo
env_id: SlewCrane-v1
source: 'python train.py --algo ppo --env SlewCrane-v1 --seed 0 -n 5000000, from scratch
  (run with --hyperparams gamma:0.999 ent_coef:0.01 and the aligned potential 100/50/50/50
  in env_kwargs: the defaults since, so the default command trains the same run);
  best model at 4.8 M steps, 5.025 s = 1.27x the LP limit'
best_eval:
  timesteps: 4800000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 10.0
  time_to_usable: 5.025
  residual_offset: 0.004029766909907639
  mean_reward: -5.050000190734863
  ratio: 1.2721518987341773
  wall_time_s: 714.1329176190011
training_wall_time_s: 761.4561332779995
training_steps: 5004800
config:
  algo: ppo
  env_id: SlewCrane-v1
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
    env_kwargs:
      reward_config:
        potential: 100
        potential_band: 50
        potential_oscillation: 50
        potential_oscillation_lin: 50
