# PPO hyperparameters, keyed by env id (RL Baselines3 Zoo's style).
# Special keys (not PPO arguments): n_envs, n_timesteps, policy, normalize, hold_load_init,
# env_kwargs, demo_starts, kickstart, frame_stack, residual (agents/rl.py SPECIAL_KEYS).
# Override any of them with `python train.py --algo ppo --hyperparams key:value ...`.
SlewCrane-v0: &slewcrane
  n_envs: 16
  n_timesteps: !!float 5e6
  policy: MlpPolicy
  normalize: {norm_obs: true, norm_reward: false}
  hold_load_init: true        # start from the policy whose mean action holds M0 (SPEC §6)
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

# Robust start-ups (SPEC §9): the plant drawn at each reset, SPEC §9's realistic sensors (noise,
# one control period late); the informed env also observes the measured plant (l, l1, rho, m, m1).
# The policy sees its last 4 observations (RL Zoo's frame_stack): memory to filter the noise and
# to tell the plant from its response (docs/robust.md: blind, 100 held-out plants, the 90th
# percentile ratio 3.31 with it against 4.58 without; the median 2.29 against 2.38). The blind
# configuration does not meet issue 13's bars.
SlewCraneRandom-v0: &robust
  <<: *slewcrane
  n_timesteps: !!float 8e6
  frame_stack: 4
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
    sensors: realistic
  # Demonstration starts from each of 16 plants' own LP start (per-plant teachers; an episode that
  # starts from a state runs that state's plant).
  demo_starts:
    teacher: optimal
    fraction: 0.5
    teacher_kwargs: {limits: {command: 0.95, offset: 1.2, elastic: 200000.0}}
    plants: 16

# The informed start-up as a residual policy (agents/residual.py): the network adds a correction
# (at most half the drive's torque) to the `robust` baseline designed, at each episode's start,
# from the measured plant (the LP plan that stands the unmeasured stiffness, with LQG feedback: the
# strongest informed design). It starts as that baseline (a near-zero output); the value function
# alone learns for the first 250 k steps, then PPO with a small learning rate and exploration
# noise (0.5 * exp(-2.3) = 5 % of M_max). No hold-load init, no demonstration starts (the base's
# plan starts at rest), no torque-reserve term (the base's plan uses the full torque). Measured
# (docs/robust.md): PPO finds no improvement on the base; larger learning rates or noise walk away
# from it, this one stays near it for about 1 M steps, and the best model is chosen on the 8
# evaluation plants. Does not beat `robust` (issue 13's bar).
SlewCraneInformed-v0: &informed
  <<: *robust
  n_timesteps: !!float 1e6
  hold_load_init: false
  demo_starts: null
  residual: {base: robust, scale: 0.5, warmup: 250000}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 2.0, bonus_usable: 3.0}
    sensors: realistic
  learning_rate: !!float 3e-5
  ent_coef: 0.0
  policy_kwargs:
    net_arch: {pi: [64, 64], vf: [64, 64]}
    activation_fn: tanh
    log_std_init: -2.3

# Braking (SPEC §8): the start-up's configuration with a 50x torque-rate weight (5x, cost cap 2:
# 4.54 s, 1.23x, but a torque-rate integral of 886 kN m, twice the direct stop's), and demonstration
# starts on the smoothest 5 s stop (the LP plan of that length: usable at 4.70 s, 1.27x the stop's
# LP limit of 3.7 s, torque-rate integral 295 kN m against the direct stop's 431; the shortest
# plans need 1.0 MN m: a stop within 1.15x cannot beat the direct stop on that yardstick).
SlewCraneStop-v0: &stop
  <<: *slewcrane
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 3.0, bonus_usable: 3.0, w_torque_reserve: 1.0,
                    w_torque_rate: 10.0}
  demo_starts:
    teacher: optimal
    fraction: 0.5
    teacher_kwargs: {limits: {duration: 5.0}}

SlewCraneStopRandom-v0:
  <<: *stop

# The informed stop: the informed start-up's residual policy on the stop's robust tracking design,
# with SB3's own initialisation of the action head (zero_init: false, as trained and shipped:
# docs/robust.md).
SlewCraneStopInformed-v0:
  <<: *informed
  residual: {base: robust, scale: 0.5, warmup: 250000, zero_init: false}
  env_kwargs:
    reward_config: {w_speed_lin: 0.5, w_oscillation_lin: 1.0, cost_cap: 3.0, bonus_usable: 3.0}
    sensors: realistic

# The point-to-point slew (SPEC §8): one policy for every target angle (drawn per episode, 15-180
# degrees). Training reward: the move's terms (position instead of speed as the progress, the
# speed limit charged in band units: 0.6 % over the limit costs the whole cap), a steep position
# log term for the last metres; demonstration starts on the LP plans under the start-up's limits
# to 30, 90 and 180 degrees. Not yet a working configuration (docs/experiments.md): with
# w_position_log 0.5, w_position_lin 1, w_overspeed 2, cap 2 and with 0.3, 0.5, 1, cap 3, 5 M-step
# runs overspeeded to 1.4-1.7 omega* on 180-degree moves and crept the last metres, never usable;
# these weights with gamma 0.995 were usable at 30 degrees only; with gamma 0.998 (a 25 s horizon)
# and 512-step rollouts every angle is usable (seed 0: 1.45x the LP limit at 90 degrees) but the
# 180-degree move still peaks at 1.75 omega*.
SlewCraneMove-v0: &move
  <<: *slewcrane
  gamma: 0.998
  n_steps: 512
  env_kwargs:
    reward_config: {w_position_log: 1.0, w_position_lin: 0.3, w_oscillation_lin: 1.0, w_overspeed: 10.0,
                    cost_cap: 3.0, bonus_usable: 3.0, w_torque_reserve: 1.0}
    overspeed_trip: 0.02        # training episodes end once beta' > 1.02 omega* (the bar's limit)
  demo_starts:
    teacher: optimal
    fraction: 0.5
    teacher_kwargs: {limits: {command: 0.95, offset: 1.2, elastic: 200000.0}}

SlewCraneMoveRandom-v0:
  <<: *move
