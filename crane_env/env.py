"""Gymnasium environments of a jib crane's slewing drive (SPEC §1-4, §8): the plant plus a task.

Registered on ``import crane_env``: ``SlewCrane-v0`` (the anti-sway start-up, nominal
parameters) and ``SlewCraneRandom-v0`` (parameters drawn at each reset), and the same pair for
each other task of :mod:`crane_env.tasks` (``SlewCraneStop-v0``, ``SlewCraneMove-v0``, ...). The
definitions every task shares (observation, reward, termination, randomisation) live in
:mod:`crane_env.task`, the task's own in its module of :mod:`crane_env.tasks`; the vector env
:mod:`crane_env.vector_env` uses the same. :class:`SlewCraneEnv` is the start-up's env (its
docstring is ``SlewCrane-v0``'s card); :class:`SlewCraneStopEnv` and :class:`SlewCraneMoveEnv`
are the same env with another task and their own cards.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import dynamics as dyn
from . import metrics
from .params import DEFAULT_PARAMS, CraneParams
from .simulate import Rollout
from .sensors import PLANT_BOUND, PLANT_ENTRIES, SensorConfig, Sensors, make_sensors, measure_plant, plant_entries
from .tasks import Task, make_task
from .tasks.move import move_task
from .task import (
    N_LINEAR,
    O_DG,
    O_DP,
    O_M,
    O_MCN,
    O_NU,
    O_NU1,
    O_SPEED,
    NU_SCALE,
    OBS_HIGH,
    SWAY_LIMIT,
    OBS_DIM,
    N_OUT,
    RewardConfig,
    TaskMaps,
    check_param_ranges,
    check_target_speed,
    default_param_ranges,
    episode_setup,
    merge_param_ranges,
    obs_high,
    positive,
    real_array,
    reward_plan,
    reward_scalar,
    scalar_reward_task,
    state_from_observation,
    task_maps,
)

__all__ = ["EnvConfig", "RewardConfig", "SlewCraneEnv", "SlewCraneMoveEnv", "SlewCraneStopEnv", "state_from_observation"]

_N = dyn.N_TORQUE  # 9 state entries; the step map's input is (x, M_cmd, 1)
_SWAY = SWAY_LIMIT / NU_SCALE
_HI = tuple(OBS_HIGH[:N_LINEAR].tolist())  # bounds of the observation's linear entries
#: Keys of every step's info (SlewCraneEnv._info builds them; the vector env uses them too).
_INFO_KEYS = ("d_g", "d_p", "M", "Mc", "crane_speed", "time", "sway_limit", "non_finite")


@dataclass(frozen=True)
class EnvConfig:
    """The constructor arguments shared by the single and the vector env, validated.

    ``param_ranges`` holds the ranges actually drawn (the defaults updated with the given
    ones) when ``randomize``, else ``None``; ``reward_config`` is always a :class:`RewardConfig`
    (a mapping overrides the task's default weights); ``task`` a :class:`~crane_env.tasks.base.Task`;
    ``episode_seconds`` ``None`` is the task's default.

    Raises:
        ValueError: naming the argument, for a bad value.
    """

    params: CraneParams | None = None
    dt: float = 0.05
    n_substeps: int = 10
    episode_seconds: float | None = None
    target_speed: float | None = None
    randomize: bool = False
    param_ranges: Mapping[str, tuple[float, float]] | None = None
    render_mode: str | None = None
    record_substeps: bool = False
    reward_config: RewardConfig | Mapping[str, float] | None = None
    start_states: Any = None
    start_fraction: float = 1.0
    task: Task | str | None = None
    sensors: SensorConfig | str | Mapping[str, Any] | None = None
    informed: bool = False
    start_plants: Any = None

    def __post_init__(self) -> None:
        fix = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        task = make_task(self.task)
        fix("task", task)
        fix("sensors", make_sensors(self.sensors))
        if self.episode_seconds is None:
            fix("episode_seconds", task.episode_seconds)
        params = DEFAULT_PARAMS if self.params is None else self.params
        if not isinstance(params, CraneParams):
            raise ValueError(f"params must be a CraneParams or None, got {params!r}")
        fix("params", params)
        fix("dt", positive("dt", self.dt))
        n_sub = self.n_substeps
        if isinstance(n_sub, bool) or not isinstance(n_sub, (int, np.integer)) or n_sub < 1:
            raise ValueError(f"n_substeps must be a positive integer, got {n_sub!r}")
        fix("n_substeps", int(n_sub))
        T = positive("episode_seconds", self.episode_seconds)
        fix("episode_seconds", T)
        n = round(T / self.dt)
        if n < 1 or abs(n * self.dt - T) > 1e-9 * max(1.0, T):
            raise ValueError(f"episode_seconds ({T}) must be a whole number of control periods dt={self.dt}")
        fix("target_speed", check_target_speed(self.target_speed))
        for name in ("randomize", "record_substeps", "informed"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
            fix(name, bool(getattr(self, name)))
        if self.param_ranges is not None and not self.randomize:
            raise ValueError("param_ranges needs randomize=True (or SlewCraneRandom-v0)")
        if self.randomize:
            fix("param_ranges", merge_param_ranges(default_param_ranges(params), self.param_ranges))
            check_param_ranges(params, self.param_ranges)
        modes = SlewCraneEnv.metadata["render_modes"]
        if self.render_mode is not None and self.render_mode not in modes:
            raise ValueError(f"render_mode must be one of {modes} or None, got {self.render_mode!r}")
        fix("reward_config", RewardConfig.coerce(self.reward_config, RewardConfig(**task.reward_defaults)))
        reward_plan(self.reward_config, task)  # (ValueError for weights the task has no rows for)
        if self.start_states is not None:
            fix("start_states", start_states_value(self.start_states))
        if self.start_plants is not None:
            plants = tuple(self.start_plants) if not isinstance(self.start_plants, CraneParams) else None
            if self.start_states is None or plants is None or len(plants) != len(self.start_states) \
                    or not all(isinstance(q, CraneParams) for q in plants):
                raise ValueError("start_plants must be a sequence of CraneParams, one per row of start_states")
            fix("start_plants", plants)
        f = self.start_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 <= f <= 1.0:
            raise ValueError(f"start_fraction must be a number in [0, 1], got {f!r}")
        fix("start_fraction", float(f))

    def draw_start(self, rng: np.random.Generator) -> tuple[np.ndarray, CraneParams | None] | None:
        """A state of ``start_states`` with probability ``start_fraction`` (drawn with ``rng``) and its
        plant (``start_plants``' entry, else ``None``: the episode's own), else ``None`` (rest)."""
        if self.start_states is None or not rng.random() < self.start_fraction:
            return None
        i = rng.integers(len(self.start_states))
        return self.start_states[i], None if self.start_plants is None else self.start_plants[i]

    def observation_high(self) -> np.ndarray:
        """The observation's bounds (float32): the task's (:func:`~crane_env.task.obs_high`), then the
        plant entries' if ``informed`` (:data:`~crane_env.sensors.PLANT_ENTRIES`)."""
        high = obs_high(self.task)
        if self.informed:
            high = np.concatenate([high, np.full(len(PLANT_ENTRIES), PLANT_BOUND, np.float32)])
        return high

    def sensor_rows(self) -> tuple[int, tuple[int, ...]]:
        """The output rows :class:`~crane_env.sensors.Sensors` measures: their number (the
        observation's layout, :func:`~crane_env.task.observation_rows`) and the task's extra ones."""
        extra = tuple(range(N_OUT, N_OUT + len(self.task.extra_obs)))
        return N_OUT + len(extra), extra

    def noise_generator(self, seed: int | None, current: np.random.Generator | None) -> np.random.Generator | None:
        """The generator of the sensors' noise and the plant measurement after ``reset(seed=seed)``:
        its own stream of ``seed`` (the plant draws do not depend on the sensors), ``current``
        without a seed, a fresh one at first; ``None`` for ideal, blind sensing (nothing to draw)."""
        if self.sensors.ideal and not self.informed:
            return None
        if seed is not None:
            return np.random.default_rng([int(seed), _NOISE_STREAM])
        return current if current is not None else np.random.default_rng()

    @property
    def n_steps(self) -> int:
        """Control steps in an episode (``episode_seconds / dt``)."""
        return round(self.episode_seconds / self.dt)

    def maps(self, params: CraneParams, target_speed: float) -> TaskMaps:
        """The cached :func:`~crane_env.task.task_maps` of an episode."""
        return task_maps(params, target_speed, self.dt, self.n_substeps, self.task)


#: The second word of the noise generator's seed (its own stream of the reset's seed).
_NOISE_STREAM = 0x5E5305

#: The ``reset`` option that starts the episode from a given plant state instead of rest (eq. 17).
INITIAL_STATE = "initial_state"


def initial_state_value(value: Any) -> np.ndarray:
    """``options["initial_state"]`` as a float64 state ``(9,)`` (``alpha, beta, phi, psi``, their
    rates, ``M``: :mod:`crane_env.dynamics`); ``ValueError`` for a wrong shape or a non-finite entry."""
    try:
        x = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"options['{INITIAL_STATE}'] must be {_N} numbers (the plant state), got {value!r}") from None
    if x.shape != (_N,):
        raise ValueError(f"options['{INITIAL_STATE}'] must have shape ({_N},), got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"options['{INITIAL_STATE}'] must be finite, got {x.tolist()}")
    return x


def start_states_value(value: Any) -> np.ndarray:
    """The ``start_states`` argument as a read-only float64 array ``(K, 9)`` of finite plant states."""
    try:
        x = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"start_states must be an array of plant states (K, {_N}), got {value!r}") from None
    if x.ndim != 2 or x.shape[1] != _N or len(x) == 0:
        raise ValueError(f"start_states must have shape (K, {_N}) with K >= 1, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("start_states must be finite")
    x.setflags(write=False)
    return x


def action_value(action: Any) -> float:
    """The one action entry as a float clipped to ``[-1, 1]``.

    Raises:
        ValueError: if the action is not of shape ``(1,)`` or is NaN or infinite.
    """
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        v = action.item()
    else:
        arr = real_array(action, "action", "(1,)")
        if arr.shape != (1,):
            raise ValueError(f"action must have shape (1,), got shape {arr.shape}")
        v = float(arr[0])
    if not math.isfinite(v):
        raise ValueError(f"action must be finite, got {action!r}")
    return -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)


class SlewCraneEnv(gym.Env[np.ndarray, np.ndarray]):
    """Start a jib crane's slewing drive without setting its double-pendulum load swinging.

    ## Description

    A jib crane slews about its vertical axis, driven through an elastic transmission by a
    torque-controlled drive. Its gripper hangs from the jib head on a rope and the payload
    from the gripper on a second rope: a double pendulum in the slewing plane. From rest,
    bring the crane to the target speed ``omega*`` (the induction motor's loaded speed,
    0.0947 rad/s) as fast as possible and leave gripper and payload hanging still, with no
    oscillation left in the transmission either (SPEC §4). The model is the linear eq. 16
    (``sin nu ~ nu``) with the drive's current loop ``M' = (M_cmd - M)/tau_M`` (SPEC §3),
    integrated by RK4 (``n_substeps`` per control period, precomputed as one affine map).

    ## Action Space

    ``Box(-1, 1, (1,), float32)``: the torque command ``M_cmd = a * M_max`` (``M_max`` = 190 kN m),
    held for one control period ``dt``. Out-of-range actions are clipped; NaN, infinite or
    wrongly shaped actions raise ``ValueError``. The action that holds the load is
    ``M0 / M_max`` (0.1355 at the nominal parameters).

    ## Observation Space

    ``Box(-high, high, (11,), float32)`` with finite bounds; ``w`` is the target speed:

    | idx | name                  | definition                    | bounds   |
    |-----|-----------------------|-------------------------------|----------|
    | 0   | speed_error           | ``beta'/w - 1``               | +-50     |
    | 1   | motor_speed_error     | ``alpha'/w - 1``              | +-50     |
    | 2   | drive_torque          | ``M / M_max``                 | +-1      |
    | 3   | elastic_torque        | ``Mc / M_max``                | +-20     |
    | 4   | gripper_rope          | ``nu1 / (0.1 rad)``           | +-10     |
    | 5   | payload_rope          | ``nu / (0.1 rad)``            | +-10     |
    | 6   | gripper_rope_rate     | ``nu1' / (0.2 rad/s)``        | +-50     |
    | 7   | payload_rope_rate     | ``nu' / (0.2 rad/s)``         | +-50     |
    | 8   | speed_zoom            | ``tanh((beta'/w - 1) / 0.02)`` | +-1     |
    | 9   | gripper_offset_zoom   | ``tanh(d_g / 0.05 m)``        | +-1      |
    | 10  | payload_offset_zoom   | ``tanh(d_p / 0.05 m)``        | +-1      |

    ``beta'``, ``alpha'``: crane and motor speeds; ``M``: drive torque; ``Mc = c (alpha-beta) +
    b2 (alpha'-beta')``: elastic torque in the transmission; ``nu1``, ``nu``: rope angles (eq. 5);
    ``d_g``, ``d_p``: gripper and payload offsets from the jib head's plumb line. Entries 8-10 zoom
    in on the usable band (2 % speed, 5 cm offsets). No time entry: the task is stationary.
    Entries 0-7 are clipped to their bounds and determine the plant state up to the absolute
    angle: :func:`state_from_observation` rebuilds it for full-state controllers (LQR).

    ## Rewards

    In ``[0, 1]`` per step (weights in :class:`~crane_env.task.RewardConfig`). With
    ``z_s = (beta'/w - 1)/0.02`` (1 = the speed band's edge), ``e = |beta'/w - 1|``,
    ``z_o = sqrt(E_osc/E_ref)`` the oscillation left in the ropes and the transmission relative
    to the quasi-static accelerating state (:func:`~crane_env.task.oscillation_coordinates`;
    ``z_o = 1`` is a 5 cm payload swing) and ``L(z) = log(1 + |z|) / log(51)``:

        cost  = min(3, 0.5 L(z_s) + 1.0 e + 1.0 L(z_o) + 0.5 z_o/20 + 0.2 |dM|/M_max)
        bonus = 1.0 [usable: |beta'/w - 1| <= 2 %, |d_g| <= 5 cm, |d_p| <= 5 cm]
        r     = (3 - cost + bonus) / 4

    ``dM`` is the drive torque's change over the step (smooth torque; no chatter). The speed
    terms pull all the way to ``w`` (log: steep near the band; linear: no stalling short); the
    oscillation terms charge what is left to swing, not the deflection an acceleration needs
    (``E_osc`` is zero for a rigid, swing-free acceleration at any torque), so the return is
    highest for the fastest start that ends still, with a quiet transmission, inside the band.
    At rest the reward is 0.375; usable, still and steady, 1. It ranks starts as the yardsticks
    do (a zero-residual start > the direct start's torque replayed > holding ``M0``).

    ## Starting State

    At rest with the transmission pre-strained by the resisting torque (eq. 17):
    ``alpha = M0/c``, all other positions and rates zero, ``M = M0``. ``SlewCraneRandom-v0``
    draws the parameters at each reset with ``self.np_random`` (uniformly: ``m`` 1000-3000 kg,
    ``m1`` 250-1000 kg, ``l`` 3-8 m, ``l1`` 6-15 m, ``rho`` 15-35 m, ``c`` +-20 %).

    ## Episode End

    Truncated after ``episode_seconds`` (20 s, 400 steps). Terminated if ``|nu1|`` or ``|nu|``
    exceeds 0.5 rad (the small-angle model no longer holds; ``info["sway_limit"]``) or the state
    is no longer finite (``info["non_finite"]``; the observation is then zeros, the reward 0).

    ## Info

    Every ``reset`` and ``step``: ``d_g``, ``d_p`` [m], ``M``, ``Mc`` [N m], ``crane_speed``
    [rad/s], ``time`` [s], ``sway_limit``, ``non_finite``. At the episode's end,
    ``info["yardsticks"]``: the SPEC §4 yardsticks of the episode (:func:`crane_env.metrics.yardsticks`),
    all floats: ``nan`` marks one the episode did not reach (``t95``: never at 95 % speed;
    ``time_to_usable``: not usable to the end), never ``None``, so that libraries that stack infos
    into arrays (tianshou, torchrl) can store them. ``env.unwrapped.yardsticks()`` and the JSON
    reports give ``None`` (``null``) for these instead.

    ## Sensors and the informed observation

    ``sensors="ideal"`` (the default) observes the state exactly and at once. ``sensors="realistic"``
    (SPEC §9, :mod:`crane_env.sensors`): the rope angles with white noise of 1 cm at the rope's end
    (``sigma(nu1) = 0.01/l1``, ``sigma(nu) = 0.01/l`` rad; the offsets ``d_g``, ``d_p`` from the same
    readings), the rope rates as the measured angles' filtered derivative (time constant 0.1 s), the
    speeds with 0.2 % of ``omega*``, the torques with 1 % of ``M_max``, every reading one control
    period (50 ms) late (the first observation repeats the start's). A dict of
    :class:`~crane_env.sensors.SensorConfig` fields sets other figures (``{"rope_noise": 0.02,
    "delay": 2}``, over the realistic ones). The noise has its own stream of the reset's seed.
    Rewards, terminations, infos and yardsticks are those of the true state.

    ``informed=True`` (``SlewCraneInformed-v0``: the random plant of ``SlewCraneRandom-v0``, which
    stays blind) appends what the crane measures of its plant, drawn at each reset (uniform errors:
    lengths within 1 %, masses within 5 %; ``c`` is not measured):

    | idx    | name                | definition                     | bounds |
    |--------|---------------------|--------------------------------|--------|
    | d+0    | payload_rope_length | ``(l - 5.5 m) / 2.5 m``        | +-3    |
    | d+1    | gripper_rope_length | ``(l1 - 10.5 m) / 4.5 m``      | +-3    |
    | d+2    | outreach            | ``(rho - 25 m) / 10 m``        | +-3    |
    | d+3    | payload_mass        | ``(m - 2000 kg) / 1000 kg``    | +-3    |
    | d+4    | gripper_mass        | ``(m1 - 625 kg) / 375 kg``     | +-3    |

    (``d`` = the task's observation length: 11 here, 13 for the move; SPEC §9's spread maps to
    [-1, 1]). ``env.unwrapped.measured_params`` is the measured plant as a
    :class:`~crane_env.params.CraneParams` (``c`` and the rest: the design values), for classical
    controllers designed from it; ``None`` for a blind env. The stop's and the move's informed
    envs: ``SlewCraneStopInformed-v0``, ``SlewCraneMoveInformed-v0``.

    ## Recording

    ``env.unwrapped.rollout()``: the episode so far as a :class:`~crane_env.simulate.Rollout`
    (every control step, or every RK4 substep with ``record_substeps=True``);
    ``env.unwrapped.commands``: the clipped ``M_cmd`` per step [N m]; ``.yardsticks()``: the
    SPEC §4 yardsticks so far; ``.state``: the plant state (9 entries).

    ## Arguments

    ```python
    import gymnasium as gym, crane_env
    env = gym.make("SlewCrane-v0", render_mode="rgb_array")
    env = gym.make("SlewCrane-v0", episode_seconds=40, max_episode_steps=800, record_substeps=True)
    env = gym.make("SlewCraneRandom-v0", param_ranges={"m": (1500, 2500), "c": None})
    env = gym.make("SlewCraneInformed-v0", sensors="realistic")   # SPEC §9: unknown plant, real sensors
    envs = gym.make_vec("SlewCrane-v0", num_envs=1024, vectorization_mode="vector_entry_point")
    ```

    * ``params``: :class:`~crane_env.params.CraneParams` (nominal by default).
    * ``dt``: control period [s] (0.05); ``n_substeps``: RK4 substeps per period (10).
    * ``episode_seconds``: episode length [s] (20). With ``gymnasium.make`` also pass
      ``max_episode_steps = episode_seconds/dt`` (the registered TimeLimit is 400 steps).
    * ``target_speed``: [rad/s] (``params.omega_star``).
    * ``randomize``: draw the parameters at each reset; ``param_ranges``: ``{field: (low, high)}``
      merged over the defaults (``None`` stops drawing a field).
    * ``render_mode``: ``"rgb_array"`` (top view + bars, headless) or ``"human"`` (a window, where a display is).
    * ``record_substeps``: record every RK4 substep for :meth:`rollout` (else every control step).
    * ``reward_config``: :class:`~crane_env.task.RewardConfig` or a dict of its fields.
    * ``start_states``: plant states ``(K, 9)`` in the task frame (:attr:`frame_state`: the move's
      angles from its target); each reset starts from one of them (drawn with ``np_random``) with
      probability ``start_fraction`` (1), else from the task's start; ``start_plants``: the
      :class:`~crane_env.params.CraneParams` of each state (``K`` of them: an episode that starts
      from a state runs its plant; per-plant demonstrations on a randomised env). For training from
      states a good start passes through (:mod:`agents.demo_starts`); evaluation starts from rest.
    * ``task``: the task (:mod:`crane_env.tasks`; the start-up here; :class:`SlewCraneStopEnv` and
      :class:`SlewCraneMoveEnv` are this env with the stop and the move).
    * ``sensors``: ``"ideal"`` (default), ``"realistic"``, or a dict of
      :class:`~crane_env.sensors.SensorConfig` fields; ``informed``: append the measured plant
      (see *Sensors and the informed observation*).

    ``reset(seed=..., options=...)``: ``options`` may set any CraneParams field, ``target_speed``
    and ``param_ranges`` for that episode, and ``initial_state`` (9 numbers: the plant state of
    :mod:`crane_env.dynamics`, e.g. a swinging load, instead of rest; the single env only);
    unknown keys and bad values raise ``ValueError``.
    After a reset, ``env.unwrapped.params`` and ``.target_speed`` are the episode's.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 20}

    #: The task of an env made without a ``task`` argument (the subclasses' own).
    default_task: str = "start"

    def __init__(
        self,
        params: CraneParams | None = None,
        dt: float = 0.05,
        n_substeps: int = 10,
        episode_seconds: float | None = None,
        target_speed: float | None = None,
        randomize: bool = False,
        param_ranges: Mapping[str, tuple[float, float]] | None = None,
        render_mode: str | None = None,
        record_substeps: bool = False,
        reward_config: RewardConfig | Mapping[str, float] | None = None,
        start_states: np.ndarray | None = None,
        start_fraction: float = 1.0,
        task: Task | str | None = None,
        sensors: SensorConfig | str | Mapping[str, Any] | None = None,
        informed: bool = False,
        start_plants: Any = None,
    ) -> None:
        self.config = EnvConfig(
            params, dt, n_substeps, episode_seconds, target_speed, randomize, param_ranges,
            render_mode, record_substeps, reward_config, start_states, start_fraction,
            self.default_task if task is None else task, sensors, informed, start_plants,
        )  # fmt: skip
        self.task: Task = self.config.task
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.config.dt}
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        high = self.config.observation_high()
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        cfg = self.config
        n_rows, extra = cfg.sensor_rows()
        self._sensors = None if cfg.sensors.ideal else Sensors(cfg.sensors, 1, cfg.dt, n_rows, extra)
        self._ideal = self._sensors is None and not cfg.informed  # the observation is the state's
        self._trip = self.task.trip_level()  # (the move's overspeed trip, if set)
        self._noise: np.random.Generator | None = None  # the sensors' generator (EnvConfig.noise_generator)
        #: The plant as measured at the episode's start (``informed`` envs, SPEC §9), else ``None``.
        self.measured_params: CraneParams | None = None
        self._plant_obs = np.zeros(0, np.float32)
        self._extra_obs = tuple((N_OUT + i, e.bound, e.zoom) for i, e in enumerate(self.task.extra_obs))
        self._reward_cfg = self.config.reward_config
        self._reward_task = scalar_reward_task(self._reward_cfg, self.task)
        self._n_steps, self._dt = self.config.n_steps, self.config.dt
        self._n_rec = self.config.n_substeps if self.config.record_substeps else 1  # recorded rows per step
        self._viewer = None
        p = self.config.params
        self._begin(self.config.maps(p, p.omega_star if self.config.target_speed is None else self.config.target_speed))

    # ------------------------------------------------------------------ episode
    def _begin(self, maps: TaskMaps, theta: float = 0.0) -> None:
        """Start an episode at the task's start with the given (cached) maps and target angle;
        allocate the recording."""
        self._maps = maps
        self.params: CraneParams = maps.params
        self.target_speed: float = maps.target_speed
        self.target_angle: float = theta  # [rad] (the move's; 0 for the tasks without one)
        self._G = maps.G
        self._M_max = maps.params.M_max
        self._z = np.empty(_N + 2)
        self._z[_N] = 0.0
        self._z[_N + 1] = 1.0
        self._k = 0
        self._alloc(self._n_steps)
        y0 = maps.y0 if theta == 0.0 else maps.rows(self.task.initial_state(maps.params, maps.target_speed, theta))
        self._set_state(y0)

    def _set_state(self, y: np.ndarray) -> None:
        """Put the episode at the (task-frame) rows ``y = (x, outputs(x))``; returns nothing."""
        self._z[:_N] = self._X[0] = y[:_N]
        self._m = float(y[_N + O_M])
        self._y0 = y

    def _alloc(self, n_steps: int) -> None:
        X = np.empty((n_steps * self._n_rec + 1, _N))
        cmd = np.empty(n_steps)
        if self._k:  # growing (stepping past the episode's end): keep what is recorded
            rows = self._k * self._n_rec + 1
            X[:rows] = self._X[:rows]
            cmd[: self._k] = self._cmd[: self._k]
        self._X, self._cmd, self._cap = X, cmd, n_steps

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode at rest (eq. 17); see the class docstring for ``options``."""
        super().reset(seed=seed)
        self._seed = seed  # (the sensors' stream: EnvConfig.noise_generator)
        cfg = self.config
        x0 = None
        if options is not None and isinstance(options, Mapping) and INITIAL_STATE in options:
            options = dict(options)
            x0 = initial_state_value(options.pop(INITIAL_STATE))
        params, target, theta = episode_setup(
            options, cfg.params, cfg.target_speed, cfg.param_ranges, self.np_random, self.task
        )
        self._begin(cfg.maps(params, target), theta)
        if x0 is not None:  # a given absolute start (initial_state): the state and its outputs
            self._set_state(self._maps.rows(self.task.from_absolute(x0, theta)))
        elif (drawn := cfg.draw_start(self.np_random)) is not None:  # a start state: in the task frame
            x0, plant = drawn
            if plant is not None:  # (a state of another plant's demonstration: the episode runs that plant)
                self._begin(cfg.maps(plant, target), theta)
            self._set_state(self._maps.rows(x0))
        y = self._y0.tolist()
        if self._ideal:
            obs = self._obs(y[_N:])
        else:
            obs = self._sense(y[_N:], start=True)
        info = self._info(y, 0.0, False, False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold ``M_cmd = action * M_max`` for one control period (RK4 affine map, SPEC §3)."""
        u = action_value(action) * self._M_max
        z = self._z
        z[_N] = u
        k = self._k + 1
        if k > self._cap:
            self._alloc(2 * self._cap)
        if self._n_rec > 1:  # record_substeps: every RK4 substep but the last (the step map gives it)
            self._X[(k - 1) * self._n_rec + 1 : k * self._n_rec] = self._maps.plant.affine.substeps(z[:_N], u)[:-1]
        y = self._G.dot(z)  # (x_next, outputs(x_next)) in one product (crane_env.task.task_maps)
        z[:_N] = self._X[k * self._n_rec] = y[:_N]
        self._cmd[k - 1] = u
        self._k = k
        yl = y.tolist()
        f = yl[_N:]
        m_prev, self._m = self._m, f[O_M]
        finite = math.isfinite(sum(yl))
        sway = abs(f[O_NU1]) > _SWAY or abs(f[O_NU]) > _SWAY
        tripped = self._trip is not None and f[O_SPEED] > self._trip
        if finite:
            r = reward_scalar(f, m_prev, self._reward_cfg, self._reward_task)
            obs = self._obs(f) if self._ideal else self._sense(f)
        else:  # the state blew up: a valid observation, the lowest reward
            r, obs = 0.0, np.zeros(self.observation_space.shape, np.float32)
        terminated = sway or tripped or not finite
        truncated = k >= self._n_steps
        info = self._info(yl, k * self._dt, sway, not finite)
        if terminated or truncated:
            info["yardsticks"] = metrics.to_info(self.yardsticks())  # numeric: NaN, not None
        if self.render_mode == "human":
            self.render()
        return obs, r, terminated, truncated, info

    def _sense(self, f: list[float], start: bool = False) -> np.ndarray:
        """The observation of the true outputs ``f`` through the env's sensors and plant measurement
        (:mod:`crane_env.sensors`; ``start``: the episode's first, which also measures the plant)."""
        cfg = self.config
        if start:
            self._noise = cfg.noise_generator(self._seed, self._noise)
            if cfg.informed:
                self.measured_params = measure_plant(self.params, self._noise, cfg.sensors, design=cfg.params)
                self._plant_obs = plant_entries(self.measured_params)
        if self._sensors is not None:
            R = np.array(f[: self._sensors.n_rows])[:, None]
            if start:
                self._sensors.set_plants(np.zeros(1, np.intp), [self.params], np.array([self.target_speed]))
                f = self._sensors.reset(np.zeros(1, np.intp), R, self._noise)[:, 0].tolist()
            else:
                f = self._sensors.step(R, self._noise)[:, 0].tolist()
        obs = self._obs(f)
        return np.concatenate([obs, self._plant_obs]) if cfg.informed else obs

    def _obs(self, f: list[float]) -> np.ndarray:
        """Scalar path of :func:`crane_env.task.observation` (tests check they agree)."""
        a, b, c, d, e, g, h, i, zs, zg, zp = f[:OBS_DIM]
        if not (-_HI[0] <= a <= _HI[0] and -_HI[1] <= b <= _HI[1] and -_HI[2] <= c <= _HI[2]
                and -_HI[3] <= d <= _HI[3] and -_HI[4] <= e <= _HI[4] and -_HI[5] <= g <= _HI[5]
                and -_HI[6] <= h <= _HI[6] and -_HI[7] <= i <= _HI[7]):  # fmt: skip
            a, b, c, d, e, g, h, i = (min(max(v, -bound), bound) for v, bound in zip((a, b, c, d, e, g, h, i), _HI))
        if not self._extra_obs:
            return np.array((a, b, c, d, e, g, h, i, math.tanh(zs), math.tanh(zg), math.tanh(zp)), dtype=np.float32)
        extra = [math.tanh(f[row]) if zoom else min(max(f[row], -bound), bound) for row, bound, zoom in self._extra_obs]
        return np.array((a, b, c, d, e, g, h, i, math.tanh(zs), math.tanh(zg), math.tanh(zp), *extra), dtype=np.float32)

    @staticmethod
    def _info(yl: list[float], t: float, sway: bool, non_finite: bool) -> dict[str, Any]:
        """The step's physical quantities (keys :data:`_INFO_KEYS`) from ``(state, outputs)``."""
        return {
            "d_g": yl[_N + O_DG], "d_p": yl[_N + O_DP], "M": yl[dyn.I_M], "Mc": yl[_N + O_MCN],
            "crane_speed": yl[5], "time": t, "sway_limit": sway, "non_finite": non_finite,
        }  # fmt: skip

    # ------------------------------------------------------------------ recording
    @property
    def state(self) -> np.ndarray:
        """The current plant state ``(alpha, beta, phi, psi, alpha', beta', phi', psi', M)`` (a copy;
        absolute angles)."""
        return self.task.to_absolute(self._z[:_N].copy(), self.target_angle)

    @property
    def frame_state(self) -> np.ndarray:
        """The current plant state in the task frame (the move's angles from its target; a copy)."""
        return self._z[:_N].copy()

    @property
    def commands(self) -> np.ndarray:
        """The clipped torque commands ``M_cmd`` of the episode so far, one per step [N m]."""
        return self._cmd[: self._k].copy()

    def rollout(self) -> Rollout:
        """The episode so far as a :class:`~crane_env.simulate.Rollout` (every RK4 substep if
        ``record_substeps``, else every control step)."""
        rows = self._k * self._n_rec + 1
        t = np.arange(rows) * (self._dt / self._n_rec)
        return Rollout.from_states(t, self.task.to_absolute(self._X[:rows].copy(), self.target_angle), self.params)

    def yardsticks(self) -> dict[str, float | None]:
        """The task's yardsticks of the episode so far (:func:`crane_env.metrics.yardsticks`, SPEC §4 / §8)."""
        return metrics.yardsticks(self.rollout(), self.params, self.target_speed, task=self.task, theta=self.target_angle)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``(H, W, 3)`` uint8 frame; ``human``: draw it in a window (None)."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                'You can specify the render_mode at initialization, e.g. gym.make("SlewCrane-v0", render_mode="rgb_array")'
            )
            return None
        from .render import HumanViewer, render_frame

        frame = render_frame(self.state, self.params, self.target_speed, time=self._k * self.config.dt,
                             final_speed=self.task.final_speed,
                             target_angle=self.target_angle if self.task.target_position else None)
        if self.render_mode == "rgb_array":
            return frame
        if self._viewer is None:
            self._viewer = HumanViewer(self.metadata["render_fps"])
        self._viewer.show(frame)
        return None

    def close(self) -> None:
        """Close the human-mode window, if any."""
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None


class SlewCraneStopEnv(SlewCraneEnv):
    """Brake a slewing jib crane to rest without leaving its double-pendulum load swinging.

    ## Description

    The plant of ``SlewCrane-v0`` (eq. 16 with the torque-controlled drive, RK4 over each
    control period) with the paper's second mode as the task (SPEC §8, :mod:`crane_env.tasks.stop`):
    the crane slews steadily at ``w`` (``omega*`` = 0.0947 rad/s by default); bring it to rest as
    fast as possible with the gripper and the payload hanging still and no oscillation left in
    the transmission (which stays pre-strained by ``M0``: the drive, or the brake, holds it).

    ## Action Space

    As ``SlewCrane-v0``: ``Box(-1, 1, (1,), float32)``, ``M_cmd = a * M_max`` held for ``dt``;
    out-of-range actions are clipped, NaN/inf or wrongly shaped ones raise ``ValueError``.
    Holding ``M0 / M_max`` (0.1355) keeps the crane slewing; braking is a negative command.

    ## Observation Space

    ``Box(-high, high, (11,), float32)``: ``SlewCrane-v0``'s eleven entries with the speed errors
    measured from rest: ``speed_error = beta'/w`` (1 at the start, 0 at rest), ``motor_speed_error
    = alpha'/w``, ``speed_zoom = tanh((beta'/w) / 0.02)``; the others as ``SlewCrane-v0``
    (drive and elastic torque, rope angles and rates, offset zooms). No position entry: where the
    crane stops is reported (``stopping_angle``), not a target.

    ## Rewards

    ``SlewCrane-v0``'s reward (:class:`~crane_env.task.RewardConfig`, same default weights) with
    the speed error from rest: ``z_s = beta'/(0.02 w)``, ``e = |beta'|/w``; the usable bonus
    while ``|beta'| <= 2 % w`` and ``|d_g|, |d_p| <= 5 cm``. In ``[0, 1]`` per step.

    ## Starting State

    Steady slewing at ``w``: every rate ``w``, ``alpha - beta = M0/c``, ropes vertical, ``M = M0``,
    ``beta = 0``. ``SlewCraneStopRandom-v0`` draws the plant at each reset as ``SlewCraneRandom-v0``.

    ## Episode End

    Truncated after ``episode_seconds`` (20 s, 400 steps); terminated by the sway limit
    (``|nu1|`` or ``|nu|`` > 0.5 rad) or a non-finite state, as ``SlewCrane-v0``.

    ## Info

    As ``SlewCrane-v0``; at the episode's end ``info["yardsticks"]`` holds SPEC §8's yardsticks:
    ``time_to_usable`` (from rest: ``|beta'| <= 2 % w``, offsets within 5 cm to the end), the shared
    ones and ``stopping_angle`` [rad], how far the crane turned (no ``t95``).

    ## Arguments

    ```python
    import gymnasium as gym, crane_env
    env = gym.make("SlewCraneStop-v0", render_mode="rgb_array")
    envs = gym.make_vec("SlewCraneStop-v0", num_envs=1024, vectorization_mode="vector_entry_point")
    ```

    Those of :class:`SlewCraneEnv`; ``target_speed`` is the speed the crane slews at when braking
    starts. ``reset(options=...)`` as ``SlewCrane-v0``'s.

    ## Version History

    * v0: initial version.
    """

    default_task = "stop"


class SlewCraneMoveEnv(SlewCraneEnv):
    """Slew a jib crane by a target angle and stop there with its double-pendulum load still.

    ## Description

    The plant of ``SlewCrane-v0`` with a crane's work cycle as the task (SPEC §8,
    :mod:`crane_env.tasks.move`): from rest (eq. 17), slew by ``theta`` (drawn per episode in
    15-180 degrees, or fixed) and stop over the target with the jib head, the gripper and the
    payload within 5 cm of it on the slewing circle, as fast as possible and never faster than
    the rated speed ``w`` (``omega*``: ``beta' <= w`` at every control step).

    ## Action Space

    As ``SlewCrane-v0``: ``Box(-1, 1, (1,), float32)``, ``M_cmd = a * M_max`` held for ``dt``.

    ## Observation Space

    ``Box(-high, high, (13,), float32)``: ``SlewCrane-v0``'s eleven entries with the speed errors
    measured from rest (``speed_error = beta'/w``, ``motor_speed_error = alpha'/w``, ``speed_zoom =
    tanh((beta'/w)/0.02)``), then what is left to go:

    | idx | name           | definition                         | bounds |
    |-----|----------------|------------------------------------|--------|
    | 11  | remaining      | ``rho (theta - beta) / 10 m``      | +-50   |
    | 12  | remaining_zoom | ``tanh(rho (theta - beta) / 0.05 m)`` | +-1 |

    The observation has no ``theta`` otherwise: the state is kept with its angles measured from
    the target, so one policy serves every target angle.

    ## Rewards

    In ``[0, 1]`` per step (:class:`~crane_env.task.RewardConfig`; the move's default weights):
    with ``z_j = rho (beta - theta)/0.05 m`` and ``L(z) = log(1 + |z|)/log(51)``::

        cost  = min(3, 0.5 L(z_j) + 1.0 |theta - beta|/pi + 1.0 L(z_o) + 0.5 z_o/20
                       + 0.2 |dM|/M_max + 1.0 max(beta'/w - 1, 0)/0.02)
        bonus = 1.0 [usable: |beta'| <= 2 % w, jib head, gripper, payload within 5 cm of the target]
        r     = (3 - cost + bonus) / 4

    ``z_o`` the oscillation left (as ``SlewCrane-v0``); the last cost term charges the speed
    above the limit.

    ## Starting State

    Rest (eq. 17) at ``beta = 0``; the target ``theta`` drawn with ``np_random`` (uniformly in
    ``target_angle_range``), or fixed by ``target_angle`` or ``reset(options={"target_angle": deg})``.
    ``SlewCraneMoveRandom-v0`` draws the plant too (as ``SlewCraneRandom-v0``).

    ## Episode End

    Truncated after ``episode_seconds`` (60 s, 1200 steps); terminated by the sway limit or a
    non-finite state, as ``SlewCrane-v0``.

    ## Info

    As ``SlewCrane-v0``; at the episode's end ``info["yardsticks"]`` holds SPEC §8's yardsticks:
    ``time_to_usable`` (jib head, gripper, payload within 5 cm of the target and ``|beta'| <= 2 % w``
    to the end), the shared ones and ``peak_speed`` [rad/s] (no ``t95``).
    ``env.unwrapped.target_angle`` is the episode's target [rad]; ``.state`` and ``.rollout()``
    give absolute angles.

    ## Arguments

    ```python
    import gymnasium as gym, crane_env
    env = gym.make("SlewCraneMove-v0", target_angle=90)          # every episode 90 degrees
    env = gym.make("SlewCraneMove-v0", target_angle_range=(30, 120))
    obs, info = env.reset(options={"target_angle": 45})           # this episode 45 degrees
    ```

    Those of :class:`SlewCraneEnv`, and ``target_angle`` (degrees in (0, 360], ``None``: drawn),
    ``target_angle_range`` (degrees, (15, 180)), ``overspeed_trip`` (``None``; e.g. 0.02: the episode
    ends, terminated, once ``beta' > 1.02 w``, as a drive's overspeed protection trips; for training). ``target_speed`` is the speed limit ``w``. Bad
    angles raise ``ValueError``.

    ## Version History

    * v0: initial version.
    """

    default_task = "move"

    def __init__(
        self,
        *args: Any,
        target_angle: float | None = None,
        target_angle_range: tuple[float, float] = (15.0, 180.0),
        overspeed_trip: float | None = None,
        task: Task | str | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(*args, task=move_task(task, target_angle, target_angle_range, overspeed_trip), **kwargs)
