algo: ppo
env_id: SlewCraneManual-v0
source: 'python train.py --algo ppo --env SlewCraneManual-v0 --seed 0, from scratch
  (run with --hyperparams segment_terminal:true, the default since); 10 M steps; python
  evaluate.py --env SlewCraneManual-v0 --episodes 20 --seed 0: 100 % of 100 segments
  settled, settle/limit median 1.38, p90 1.50, worst residual sway 0.027 m (the bar
  of issue 22, a median of 1.3, not met)'
best_eval:
  timesteps: 9600000.0
  usable_fraction: 1.0
  within_target: 1.0
  beats_direct: 11.0
  time_to_usable: 4.829999999999998
  residual_offset: 0.010442458676451771
  mean_reward: -22.100046157836914
  ratio: 1.3305475504322766
  wall_time_s: 850.8371624510037
training_wall_time_s: 922.8610720630022
training_steps: 10008000
config:
  algo: ppo
  env_id: SlewCraneManual-v0
  seed: 0
  n_timesteps: 10000000
  n_envs: 16
  vec_env: native
  device: cpu
  eval_freq: 100000
  eval_episodes: 1
  eval_horizon: 75.0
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
      norm_reward: true
    hold_load_init: true
    horizon_terminal: true
    n_steps: 1500
    batch_size: 2000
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
    segment_terminal: true
