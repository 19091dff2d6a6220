# PPO hyperparameters, keyed by env id (RL Baselines3 Zoo's style).
# Special keys (not PPO arguments): n_envs, n_timesteps, policy, normalize, hold_load_init,
# env_kwargs, demo_starts, kickstart, frame_stack, residual, horizon_terminal, segment_terminal (agents/rl/config.py SPECIAL_KEYS).
# Override any of them with `python train.py --algo ppo --hyperparams key:value ...`.

# The -v1 envs (the aligned reward, spec §11), trained from scratch: the algorithm and the env
# alone, no residual base, demonstration starts, kick-start or teacher, and the env's own reward
# (no reward_config). The algorithm's own set-up (spec §11): normalised observations and rewards,
# the initial action bias (hold_load_init: the mean action holds M0).
# The learner's returns (docs/experiments.md, "PPO from scratch ... what made it usable"): whole
# episodes per rollout (n_steps 400 = the 20 s horizon), Monte-Carlo advantages (gae_lambda 1: the
# critic, which cannot see the time and so cannot predict the horizon's settlement, is only a
# baseline), and the horizon terminal for the learner (horizon_terminal: no bootstrap past the
# settlement, which closes the account). With n_steps 256 / gae_lambda 0.95, or with SB3's bootstrap
# at the horizon, no run became usable (13 runs before, 17 of bench/bench_ppo_explore.py's). The
# env's own potential is scaled for a discounted learner (RewardConfig.ALIGNED_POTENTIAL), and
# gamma 0.999 with entropy 0.01 lets it damp the swing at speed (docs/experiments.md, run m10).
# From scratch, 5 M steps: the start-up 1.27 / 1.21 / 1.29x the LP limit (seeds 0 / 1 / 2), the
# stop 1.33 / 1.31 / 1.31x (at 14 M steps, its default below: 1.30 / 1.25 / 1.27x).
SlewCrane-v1: &v1
  n_envs: 16
  n_timesteps: !!float 5e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: true}
  hold_load_init: true
  horizon_terminal: true
  n_steps: 400
  batch_size: 1600
  n_epochs: 10
  gamma: 0.999
  gae_lambda: 1.0
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -1.0

# The stop learns on past 5 M steps (docs/experiments.md, "The stop at 14 M steps"): at 14 M its
# three seeds' final evaluations are 1.30 / 1.25 / 1.27x, 13-14 minutes a training on this 2-core
# machine (17-19 k steps/s since the compiled step), the final evaluation included.
SlewCraneStop-v1:
  <<: *v1
  n_timesteps: !!float 1.4e7

# The blind start-up (spec §9) from scratch: the plant drawn at each reset, realistic sensors; the
# start-up's settings (bench/bench_algorithms.py's row beside RecurrentPPO and `adaptive`).
SlewCraneRandom-v1:
  <<: *v1
  env_kwargs: {sensors: realistic}

# The move: one policy for every target angle (drawn per episode, 15-180 degrees); the env trips
# past 1.02 omega* (its -v1 default). The learner's returns as above, a whole 60 s episode per
# rollout; 15 M steps, 26-28 minutes on this 2-core machine beside another training (8.9-9.6 k
# steps/s). With the env's potential at its move scale (MoveTask.aligned_reward) every seed has
# evaluations usable on 2 of the 3 evaluation angles (first at 4.7-8.9 M steps); at the preset's
# scale, or with n_steps 512 / gae_lambda 0.95 / no horizon terminal (the earlier default), no
# evaluation was usable (docs/experiments.md, "The move from scratch: the potential's depth").
SlewCraneMove-v1:
  <<: *v1
  n_timesteps: !!float 1.5e7
  n_steps: 1200
  batch_size: 4800

# Manual mode (spec §10; aligned from its v0 on), from scratch as the -v1 envs: one policy for
# every profile (drawn per episode); episodes of 40-75 s, each segment settled where it ends.
SlewCraneManual-v0:
  <<: *v1
  n_timesteps: !!float 1e7
  n_steps: 1500               # (an episode is 800-1500 steps: about one per rollout)
  batch_size: 2000
  # each segment's end terminal for the learner (the account settles it there; the next set-point
  # is a draw the policy never sees coming): without it no segment settled in 3-6 M steps
  segment_terminal: true

# The -v0 envs (the first reward; deprecated): the configurations shipped with teachers.
SlewCrane-v0: &slewcrane
  n_envs: 16
  n_timesteps: !!float 5e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  hold_load_init: true        # start from the policy whose mean action holds M0 (spec §6)
  # Training reward: the env's terms re-weighted (README, "Training"): swinging at speed costs
  # more than standing still, being usable earns 3x more, and the drive keeps a 5 % torque
  # reserve (no brief full-torque kicks). Same optimum: the anti-sway start.
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
  # Half the episodes start part-way through the swing-limited LP plan (agents/demo_starts.py):
  # the states a fast start passes through, not its actions.
  demo_starts:
    teacher: optimal
    fraction: 0.5
    teacher_kwargs: {limits: {command: 0.95, offset: 1.2, elastic: 200000.0}}
  n_steps: 256
  batch_size: 1024
  n_epochs: 10
  gamma: 0.995
  gae_lambda: 0.95
  learning_rate: !!float 3e-4
  clip_range: 0.2
  ent_coef: 0.01
  max_grad_norm: 0.5
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -1.0

# Robust start-ups (spec §9): the plant drawn at each reset, spec §9's realistic sensors (noise,
# one control period late); the informed env also observes the measured plant (l, l1, rho, m, m1).
# Both are residual policies (agents/residual.py) on the `adaptive` baseline: it identifies the plant
# from the readings while the crane accelerates, re-plans the LP's time-optimal start from there and
# tracks it (agents/baselines/adaptive.py; blind: within spec §9's spread, designed for the nominal
# plant; informed: within the measurement's errors of the measured plant). The network adds a
# correction (at most half the drive's torque), starts as that baseline (its action head zeroed),
# the value function alone learns for the first 200 k steps, then PPO (to 500 k) with a small learning rate
# and exploration noise (0.5 * exp(-2.3) = 5 % of M_max); the policy sees its last 4 observations
# (frame_stack). No hold-load init, no demonstration starts (the base's plan starts at rest), no
# torque-reserve term (the base's plan uses the full torque). The plain-PPO blind configuration
# shipped before (8 M steps, the start-up's reward, demonstration starts from 16 plants' LP starts)
# is recorded with its figures in docs/robust.md ("v3").
SlewCraneRandom-v0: &robust
  <<: *slewcrane
  n_timesteps: !!float 5e5
  frame_stack: 4
  hold_load_init: false
  demo_starts: null
  residual: {base: adaptive, scale: 0.5, warmup: 200000}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0}
    sensors: realistic
  learning_rate: !!float 3e-5
  ent_coef: 0.0
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -2.3

# The informed start-up: the same residual policy, its base designed at each episode's start from
# the measured plant (the observation's plant entries).
SlewCraneInformed-v0: &informed
  <<: *robust

# Braking (spec §8): a residual policy (agents/residual.py) on the `tracking` baseline whose plan is
# the smoothest zero-residual stop of 4.8 s (the LP plan of that length, `duration: 4.8`): the
# base alone is usable after 4.545 s (1.23x the stop's LP limit of 3.70 s) and beats the direct
# stop on every yardstick the issue names (its torque-rate integral 407 kN m against 431; the
# shortest plans need 1.0 MN m, and the 4.7 s plan 473). The start-up's reward with a 50x
# torque-rate weight (w_torque_rate 10), no torque-reserve term (the base's plan is the drive's
# whole command), the value function alone for 250 k steps, then PPO with a small learning rate.
SlewCraneStop-v0: &stop
  <<: *slewcrane
  n_timesteps: !!float 1e6
  hold_load_init: false
  demo_starts: null
  residual: {base: tracking, base_kwargs: {limits: {duration: 4.8}}, scale: 0.5, warmup: 250000}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 3.0, bonus_usable: 3.0, w_torque_rate: 10.0}
  learning_rate: !!float 3e-5
  ent_coef: 0.0
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -2.3

# The blind stop on drawn plants keeps the plain PPO configuration the nominal stop had before the
# residual one (docs/experiments.md, "v3": the start-up's configuration with a 50x torque-rate
# weight and demonstration starts on the smoothest 5 s stop): 1.30 / 1.33 / 1.31x on the nominal plant.
SlewCraneStopRandom-v0:
  <<: *slewcrane
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 3.0, bonus_usable: 3.0, w_torque_reserve: 1.0,
                    w_torque_rate: 10.0}
  demo_starts:
    teacher: optimal
    fraction: 0.5
    teacher_kwargs: {limits: {duration: 5.0}}

# The informed stop: the informed start-up's residual policy on the stop's robust tracking design,
# with SB3's own initialisation of the action head (zero_init: false, as trained and shipped:
# docs/robust.md).
SlewCraneStopInformed-v0:
  <<: *informed
  residual: {base: robust, scale: 0.5, warmup: 250000, zero_init: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 3.0, bonus_usable: 3.0}
    sensors: realistic

# The point-to-point slew (spec §8): one policy for every target angle (drawn per episode, 15-180
# degrees), a residual policy (agents/residual.py) on the `tracking` baseline whose plan holds the
# cruise (`free_ends: 12`: the commands are free in the plan's first and last 12 s, M0 in between;
# per target a mixture of two plans of a per-period table, agents/baselines/optimal.py), designed
# at each episode's start for the target the first observation gives. The base alone: 0.97x /
# 0.99x / 1.00x the LP limit at 30 / 90 / 180 degrees. Training reward: the move's terms (position
# instead of speed as the progress, the speed limit charged in band units, a steep position log
# term for the last metres), no torque-reserve term (the base's plan uses the full torque); the
# overspeed trip ends a training episode above 1.02 omega*. The plain PPO configurations tried
# before (docs/experiments.md) overspeeded or crept and never met the bars.
SlewCraneMove-v0: &move
  <<: *slewcrane
  n_timesteps: !!float 1e6
  gamma: 0.998
  n_steps: 512
  hold_load_init: false
  demo_starts: null
  residual: {base: tracking, base_kwargs: {limits: {free_ends: 12.0}}, scale: 0.5, warmup: 250000}
  env_kwargs:
    reward_config: {w_position_log: 1.0, w_position_lin: 0.3, w_oscillation_lin: 1.0, w_overspeed: 10.0,
                    cost_cap: 3.0, bonus_usable: 3.0}
    overspeed_trip: 0.02        # training episodes end once beta' > 1.02 omega* (the bar's limit)
  learning_rate: !!float 3e-5
  ent_coef: 0.0
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -2.3

SlewCraneMoveRandom-v0:
  <<: *move
