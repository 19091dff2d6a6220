"""The Gymnasium environment of a jib crane's slewing drive (spec §1-4, §8): the plant plus a task.

Registered on ``import crane_env``, each task of :mod:`crane_env.tasks` as one registry entry per
variant: ``SlewCrane-v0`` (the anti-sway start-up, nominal parameters), ``SlewCraneRandom-v0``
(parameters drawn at each reset), ``SlewCraneInformed-v0`` (and the measured plant observed), and
the same for the stop (``SlewCraneStop-v0``, ...) and the move (``SlewCraneMove-v0``, ...). Every id
is :class:`SlewCraneEnv` with its task's name and arguments (``task="move", target_angle=90``).
The step's definitions (observation, reward, termination, info) are :mod:`crane_env.core`'s, which
the vector env :mod:`crane_env.vector_env` evaluates on rows of ``N`` envs; this env calls them
compiled, once a step (:func:`crane_env.core.kernels.step_env`). :class:`SlewCraneEnv`'s docstring
is ``SlewCrane-v0``'s card; each task's module opens with its own (:mod:`crane_env.tasks.stop`,
:mod:`crane_env.tasks.move`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, ClassVar, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import dynamics as dyn
from . import metrics
from .core import kernels
from .core.config import RENDER_MODES, EnvConfig
from .core.episode import INITIAL_STATE, Episodes, action_value, initial_state_value
from .core.kernels import C_M, CARRY
from .core.layout import O_M, n_outputs
from .core.maps import TaskMaps, record_map
from .core.observation import check_observable, observe, state_from_observation
from .core.ops import SCALAR
from .core.reward import RewardConfig
from .core.step import INFO_ROWS, gap_info, step_info
from .params import CraneParams
from .sensors import SensorConfig
from .simulate import Rollout
from .tasks import Task

__all__ = [
    "EnvConfig",
    "RewardConfig",
    "SlewCraneEnv",
    "SlewCraneMoveEnv",
    "SlewCraneStopEnv",
    "state_from_observation",
]

_N = dyn.N_TORQUE  # 9 state entries; the step map's input is (x, M_cmd, 1)
_dot = np.ndarray.dot  # (into the recording: G.dot(z, row); np.dot's dispatch costs a quarter more)
_ONE_ENV = np.zeros(1, np.intp)  # (the env's index among the episodes' one)
_ONE_ENV.setflags(write=False)


class SlewCraneEnv(gym.Env[np.ndarray, np.ndarray]):
    """Start a jib crane's slewing drive without setting its double-pendulum load swinging.

    ## Description

    A jib crane slews about its vertical axis, driven through an elastic transmission by a
    torque-controlled drive. Its gripper hangs from the jib head on a rope and the payload
    from the gripper on a second rope: a double pendulum in the slewing plane. From rest,
    bring the crane to the target speed ``omega*`` (the induction motor's loaded speed,
    0.0947 rad/s) as fast as possible and leave gripper and payload hanging still, with no
    oscillation left in the transmission either (spec §4). The model is the linear eq. 16
    (``sin nu ~ nu``) with the drive's current loop ``M' = (M_cmd - M)/tau_M`` (spec §3),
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

    ``-v1`` (``reward="aligned"``, the default; spec §11, :mod:`crane_env.core.account`): the return
    is the task's yardstick. A control step that starts outside the usable band (``|beta'/w - 1| <=
    2 %``, ``|d_g|, |d_p| <= 5 cm``) costs ``dt``; a potential ``Phi <= 0`` (minus 100 times a lower
    bound on the time to go, the rigid crane's time for the speed error left, and 50 s terms for the
    band's last part and the oscillation: scaled so that a discounted learner feels it) shapes it,
    ``r = -dt [outside] + Phi(s') - Phi(s)``; the last step settles the account. So, undiscounted:

        usable:        return = -time_to_usable            (the LP plan: -3.75; lqr -5.0; ramp -7.5)
        never usable:  return <= -20 (the horizon)         (the direct start: -134.5; holding M0: -301.7)
        cut short:     at least what staying outside to the horizon costs (the sway limit: -953.4)

    and every controller ranks as its ``time_to_usable`` does. ``reward_config`` overrides fields of
    :class:`~crane_env.core.reward.RewardConfig` (``{"potential": 2.0}``: twice the progress term; ``{"gamma":
    0.99}``: the learner's discount in the shaping, exactly policy-invariant).

    ``-v0`` (``reward="v0"``, deprecated): in ``[0, 1]`` per step. With ``z_s = (beta'/w - 1)/0.02``
    (1 = the speed band's edge), ``e = |beta'/w - 1|``, ``z_o = sqrt(E_osc/E_ref)`` the oscillation
    left in the ropes and the transmission relative to the quasi-static accelerating state
    (:func:`~crane_env.core.layout.oscillation_coordinates`; ``z_o = 1`` is a 5 cm payload swing)
    and ``L(z) = log(1 + |z|) / log(51)``:

        cost  = min(3, 0.5 L(z_s) + 1.0 e + 1.0 L(z_o) + 0.5 z_o/20 + 0.2 |dM|/M_max)
        bonus = 1.0 [usable: |beta'/w - 1| <= 2 %, |d_g| <= 5 cm, |d_p| <= 5 cm]
        r     = (3 - cost + bonus) / 4

    It ranks slow controllers above the limit on some tasks (``docs/alignment.md``): use ``-v1``.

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
    [rad/s], ``time`` [s], ``sway_limit``, ``non_finite``, as numpy scalars (``np.float64``,
    ``np.bool_``: values with a ``dtype``, as torchrl's info reader needs). At the episode's end,
    ``info["yardsticks"]``: the spec §4 yardsticks of the episode (:func:`crane_env.metrics.yardsticks`),
    all floats, no NaN: ``inf`` marks one the episode did not reach (``t95``: never at 95 % speed;
    ``time_to_usable``: not usable to the end), never ``None``, so that libraries that stack infos
    into arrays (tianshou, whose NaN guard refuses NaN; torchrl) can store them.
    ``env.unwrapped.yardsticks()`` and the JSON reports give ``None`` (``null``) for these instead.
    With ``limit`` (on by default here), also the optimality gap (spec §11): ``info["limit_s"]``, the
    episode's LP limit (the shortest zero-residual plan: 3.95 s on the nominal start-up), and
    ``info["ratio"]``, ``time_to_usable / limit_s`` (``inf`` when never usable; the LP plan's own
    0.95: it is usable a little before its plan ends).

    ## Sensors and the informed observation

    ``sensors="ideal"`` (the default) observes the state exactly and at once. ``sensors="realistic"``
    (spec §9, :mod:`crane_env.sensors`): the rope angles with white noise of 1 cm at the rope's end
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

    (``d`` = the task's observation length: 11 here, 13 for the move; spec §9's spread maps to
    [-1, 1]). ``env.unwrapped.measured_params`` is the measured plant as a
    :class:`~crane_env.params.CraneParams` (``c`` and the rest: the design values), for classical
    controllers designed from it; ``None`` for a blind env. The stop's and the move's informed
    envs: ``SlewCraneStopInformed-v0``, ``SlewCraneMoveInformed-v0``.

    ## Recording

    ``env.unwrapped.rollout()``: the episode so far as a :class:`~crane_env.simulate.Rollout`
    (every control step, or every RK4 substep with ``record_substeps=True``);
    ``env.unwrapped.commands``: the clipped ``M_cmd`` per step [N m]; ``.yardsticks()``: the
    spec §4 yardsticks so far; ``.state``: the plant state (9 entries).

    ## Arguments

    ```python
    import gymnasium as gym, crane_env
    env = gym.make("SlewCrane-v1", render_mode="rgb_array")
    env = gym.make("SlewCrane-v1", episode_seconds=40, max_episode_steps=800, record_substeps=True)
    env = gym.make("SlewCraneRandom-v1", param_ranges={"m": (1500, 2500), "c": None})
    env = gym.make("SlewCraneInformed-v1", sensors="realistic")   # spec §9: unknown plant, real sensors
    envs = gym.make_vec("SlewCrane-v1", num_envs=1024, vectorization_mode="vector_entry_point")
    ```

    * ``params``: :class:`~crane_env.params.CraneParams` (nominal by default).
    * ``dt``: control period [s] (0.05); ``n_substeps``: RK4 substeps per period (10).
    * ``episode_seconds``: episode length [s] (20). With ``gymnasium.make`` also pass
      ``max_episode_steps = episode_seconds/dt`` (the registered TimeLimit is 400 steps).
    * ``target_speed``: [rad/s] (``params.omega_star``).
    * ``randomize``: draw the parameters at each reset; ``param_ranges``: ``{field: (low, high)}``
      merged over the defaults (``None`` stops drawing a field).
    * ``render_mode``: ``"rgb_array"`` (top view + bars, headless) or ``"human"`` (a window, where a
      display is).
    * ``record_substeps``: record every RK4 substep for :meth:`rollout` (else every control step).
    * ``reward_config``: :class:`~crane_env.core.reward.RewardConfig` or a dict of its fields.
    * ``start_states``: plant states ``(K, 9)`` in the task frame (:attr:`frame_state`: the move's
      angles from its target); each reset starts from one of them (drawn with ``np_random``) with
      probability ``start_fraction`` (1), else from the task's start; ``start_plants``: the
      :class:`~crane_env.params.CraneParams` of each state (``K`` of them: an episode that starts
      from a state runs its plant; per-plant demonstrations on a randomised env). For training from
      states a good start passes through (:mod:`agents.demo_starts`); evaluation starts from rest.
    * ``task``: the task, a name of :data:`crane_env.tasks.TASKS` (``"start"``, the default here;
      ``"stop"``, ``"move"``: every registered id is this env with its task's name) or a
      :class:`~crane_env.tasks.base.Task`; the task's own arguments are further keyword arguments
      (the move's ``target_angle``, ``target_angle_range``, ``overspeed_trip``; unknown ones raise
      ``ValueError`` naming them).
    * ``reward``: ``"aligned"`` (``-v1``, the default) or ``"v0"`` (the first reward, deprecated).
    * ``limit``: whether an episode's end reports its LP limit and ratio (``None``: when neither
      the plant nor the target is drawn per episode; ``True`` for evaluation on drawn plants: an LP
      per new plant or target, ``docs/tasks.md``).
    * ``sensors``: ``"ideal"`` (default), ``"realistic"``, or a dict of
      :class:`~crane_env.sensors.SensorConfig` fields; ``informed``: append the measured plant
      (see *Sensors and the informed observation*).

    ``reset(seed=..., options=...)``: ``options`` may set any CraneParams field, ``target_speed``
    and ``param_ranges`` for that episode, and ``initial_state`` (9 numbers: the plant state of
    :mod:`crane_env.dynamics`, e.g. a swinging load, instead of rest; the single env only);
    unknown keys and bad values raise ``ValueError``.
    After a reset, ``env.unwrapped.params`` and ``.target_speed`` are the episode's.

    ## Version History

    * v1: the aligned reward (spec §11); the move trips past ``1.02 w`` (``overspeed_trip=0.02``).
    * v0: initial version (deprecated: its reward ranks slow controllers above the limit).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": 20}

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
        reward: str = "aligned",
        limit: bool | None = None,
        **task_kwargs: Any,
    ) -> None:
        self.config = EnvConfig(
            params,
            dt,
            n_substeps,
            episode_seconds,
            target_speed,
            randomize,
            param_ranges,
            render_mode,
            record_substeps,
            reward_config,
            start_states,
            start_fraction,
            task,
            sensors,
            informed,
            start_plants,
            task_kwargs,
            reward,
            limit,
        )
        self.task: Task = self.config.task
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / self.config.dt}
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        high = self.config.observation_high()
        self.observation_space = spaces.Box(-high, high, dtype=np.float32)
        cfg = self.config
        self._ep = Episodes(cfg, 1)  # the episode's plant, angle, start and sensing
        self._ideal = self._ep.sensors is None and not cfg.informed  # the observation is the state's
        #: The plant as measured at the episode's start (``informed`` envs, spec §9), else ``None``.
        self.measured_params: CraneParams | None = None
        self._spec = cfg.observation_spec
        self._account = cfg.account()  # the aligned reward's part (spec §11), or None
        # the step's program (core.kernels: reward, account, observation, trip) and the carry it updates
        self._prog = cfg.program(observe=self._ideal, f_col=_N + 2)
        self._carry = np.zeros(CARRY + 1)
        self._final_speed = float(self.task.final_speed)
        self._signals = bool(self.task.signal_names)  # (the task's signal rows follow the outputs)
        self._n_steps, self._dt = self.config.n_steps, self.config.dt
        self._horizon = self._n_steps  # (the episode's length: the task's for its signals, else n_steps)
        self._n_rec = self.config.n_substeps if self.config.record_substeps else 1  # recorded rows per step
        self._viewer = None
        # the recording's rows (core.maps.record_map): x, M_cmd, 1, the outputs
        self._f_col = _N + 2
        self._maps: TaskMaps | None = None
        self._k = 0
        self._alloc(self._n_steps)
        p = self.config.params
        self._begin(
            self.config.maps(
                p, p.omega_star if self.config.target_speed is None else self.config.target_speed
            )
        )

    def __getstate__(self) -> dict[str, Any]:
        """The state without the recording's views (a copy makes its own)."""
        state = self.__dict__.copy()
        for key in ("_rows", "_inputs", "_z"):
            state.pop(key, None)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._views()

    # ------------------------------------------------------------------ episode
    def _begin(self, maps: TaskMaps, theta: float = 0.0) -> None:
        """Start an episode at the task's start with the given (cached) maps and target angle."""
        if maps is not self._maps:
            self._G = record_map(maps)
        self._maps = maps
        self.params: CraneParams = maps.params
        self.target_speed: float = maps.target_speed
        self.target_angle: float = theta  # [rad] (the move's; 0 for the tasks without one)
        self._M_max = maps.params.M_max
        self._k = 0
        y0 = (
            maps.y0
            if theta == 0.0
            else maps.rows(self.task.initial_state(maps.params, maps.target_speed, theta))
        )
        self._set_state(y0)

    def _set_state(self, y: np.ndarray) -> None:
        """Put the episode at the (task-frame) rows ``y = (x, outputs(x))``; returns nothing."""
        self._z = self._inputs[0]
        self._z[:_N] = y[:_N]  # (the recording's first row: the start's state; the step reads no more)
        self._carry[C_M] = y[_N + O_M]
        self._y0 = y
        if not self._signals:  # (a task with signals opens its account at the reset, with their rows)
            self._open(y[_N:])

    def _open(self, f: np.ndarray) -> None:
        """Open the aligned reward's account at the episode's first outputs ``f`` (with the signal rows)."""
        if (acct := self._account) is not None:
            t_r = acct.time_scale(self.params, self.target_speed)
            kernels.begin_env(np.ascontiguousarray(f), t_r, self._prog, self._carry)

    def _alloc(self, n_steps: int) -> None:
        """The recording for ``n_steps`` steps (allocated once, grown by stepping past the episode's end):
        :func:`~crane_env.core.maps.record_map`'s rows, every RK4 substep's with ``record_substeps`` (only
        their state entries)."""
        Y = np.zeros((n_steps * self._n_rec + 1, self._f_col + n_outputs(self.task)))
        Y[:, _N + 1] = 1.0  # (the input's 1)
        if self._k:  # growing: keep what is recorded
            rows = self._k * self._n_rec + 1
            Y[:rows] = self._Y[:rows]
        self._Y, self._cap = Y, n_steps
        self._views()

    def _views(self) -> None:
        """The recording's views: each step's row and its input ``(x, M_cmd, 1)``."""
        self._rows = list(self._Y[:: self._n_rec])
        self._inputs = [row[: _N + 2] for row in self._rows]
        self._z = self._inputs[self._k]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        """Start an episode at rest (eq. 17); see the class docstring for ``options``."""
        super().reset(seed=seed)
        x0 = None
        if options is not None and isinstance(options, Mapping) and INITIAL_STATE in options:
            options = dict(options)
            x0 = initial_state_value(options.pop(INITIAL_STATE))
        ep, idx = self._ep, _ONE_ENV
        ep.seed(seed)
        maps = ep.plants(idx, options, self.np_random)
        theta = float(ep.theta[0])
        self._begin(maps[0], theta)
        if x0 is not None:  # a given absolute start (initial_state): the state and its outputs
            y = self._maps.rows(self.task.from_absolute(x0, theta))
            check_observable(y[_N:].tolist(), f"options['{INITIAL_STATE}']")
            self._set_state(y)
        else:
            for _, x, m in ep.start_states(maps, self.np_random):  # a start state: in the task frame
                if (
                    m is not self._maps
                ):  # (a state of another plant's demonstration: the episode runs that plant)
                    self._begin(m, theta)
                self._set_state(m.rows(x))
        ep.sense(idx, [self._maps])
        self.measured_params = ep.measured[0]
        self._horizon = int(ep.horizons[0])
        f = self._y0[_N:]
        if self._signals:
            f = np.concatenate([f, ep.signal_rows(f.tolist(), 0, 0, SCALAR)])
            self._open(f)
        obs = observe(f, self._spec) if self._ideal else self._sense(f, start=True)
        info = step_info(f, self._M_max, self.target_speed, self._final_speed, 0.0, False, False)
        if self.render_mode == "human":
            self.render()
        return obs, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        """Hold ``M_cmd = action * M_max`` for one control period (RK4 affine map, spec §3)."""
        u = action_value(action) * self._M_max
        k = self._k + 1
        if k > self._cap:
            self._alloc(2 * self._cap)
        z = self._z  # the input (x, M_cmd, 1): a view of the recording's last row
        z[_N] = u
        if self._n_rec > 1:  # record_substeps: every RK4 substep but the last (the step map gives it)
            self._Y[(k - 1) * self._n_rec + 1 : k * self._n_rec, :_N] = self._maps.plant.affine.substeps(
                z[:_N], u
            )[:-1]
        y = self._rows[k]
        _dot(self._G, z, y)  # the next row: (x_next, 0, 1, outputs(x_next)) (core.maps.record_map)
        self._z = self._inputs[k]
        self._k = k
        if self._signals:  # the row with the task's signal rows after it
            y = np.concatenate([y, self._ep.signal_rows(y[self._f_col :].tolist(), 0, k, SCALAR)])
        # the step's definitions, compiled (core.kernels.step_env): reward, account, observation, ends
        obs = np.empty(self._spec.dim, np.float32)
        r, sway, trip, finite = kernels.step_env(y, self._prog, self._carry, k, obs)
        f = y[self._f_col :]
        if not finite:  # the state blew up: a valid observation, the lowest reward
            obs = np.zeros(self.observation_space.shape, np.float32)
        elif not self._ideal:
            obs = self._sense(f)
        terminated = sway or trip or not finite
        truncated = k >= self._horizon
        if (terminated or truncated) and self._account is not None:  # the end settles the account
            r += kernels.settle_env(self._prog, self._carry, k, terminated, k == self._horizon)
        info = step_info(  # (its rows as python floats: a list reads faster than an array)
            f[:INFO_ROWS].tolist(),
            self._M_max,
            self.target_speed,
            self._final_speed,
            k * self._dt,
            sway,
            not finite,
        )
        if terminated or truncated:
            rollout = self.rollout()
            info["yardsticks"] = ys = metrics.to_info(self.yardsticks(rollout))  # numeric: NaN, not None
            if self.config.limit:  # the optimality gap (spec §11)
                task, p, w, theta = self.task.for_episode(self.course), *self._episode
                segments = task.segments(rollout, p, w, theta)
                info.update(gap_info(ys["time_to_usable"], p, task, w, theta, self.config, segments))
        if self.render_mode == "human":
            self.render()
        return obs, r, terminated, truncated, info

    def _sense(self, f: np.ndarray, start: bool = False) -> np.ndarray:
        """The observation of the true outputs ``f`` through the env's sensors, with the measured plant's
        entries when informed (:class:`~crane_env.core.episode.Episodes`; ``start``: the episode's first)."""
        ep = self._ep
        if ep.sensors is not None:
            R = np.array(f[: ep.sensors.n_rows])[:, None]
            f = ep.sensed(_ONE_ENV, R, start)[:, 0]
        obs = observe(f, self._spec)
        return np.concatenate([obs, ep.plant_obs[0]]) if self.config.informed else obs

    # ------------------------------------------------------------------ recording
    @property
    def state(self) -> np.ndarray:
        """The current plant state ``(alpha, beta, phi, psi, alpha', beta', phi', psi', M)`` (a copy;
        absolute angles)."""
        return self.task.to_absolute(self._z[:_N].copy(), self.target_angle)

    @property
    def _episode(self) -> tuple[CraneParams, float, float]:
        return self.params, self.target_speed, self.target_angle

    @property
    def course(self) -> Any:
        """The current episode's signals' course (manual mode: its
        :class:`~crane_env.tasks.manual.Profile`), ``None`` for a task without signals."""
        return self._ep.courses[0]

    @property
    def frame_state(self) -> np.ndarray:
        """The current plant state in the task frame (the move's angles from its target; a copy)."""
        return self._z[:_N].copy()

    @property
    def commands(self) -> np.ndarray:
        """The clipped torque commands ``M_cmd`` of the episode so far, one per step [N m]."""
        return self._Y[: self._k * self._n_rec : self._n_rec, _N].copy()

    def rollout(self) -> Rollout:
        """The episode so far as a :class:`~crane_env.simulate.Rollout` (every RK4 substep if
        ``record_substeps``, else every control step)."""
        rows = self._k * self._n_rec + 1
        t = np.arange(rows) * (self._dt / self._n_rec)
        x = self._Y[:rows, :_N].copy()
        return Rollout.from_states(t, self.task.to_absolute(x, self.target_angle), self.params)

    def yardsticks(self, rollout: Rollout | None = None) -> dict[str, float | None]:
        """The task's yardsticks of the episode so far (:func:`crane_env.metrics.yardsticks`, spec §4,
        §8, §10; ``rollout``: :meth:`rollout`'s, if already made)."""
        task = self.task.for_episode(self.course)
        rollout = self.rollout() if rollout is None else rollout
        return metrics.yardsticks(rollout, self.params, self.target_speed, task=task, theta=self.target_angle)

    # ------------------------------------------------------------------ rendering
    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``(H, W, 3)`` uint8 frame; ``human``: draw it in a window (None)."""
        if self.render_mode is None:
            gym.logger.warn(
                "You are calling render method without specifying any render mode. "
                "You can specify the render_mode at initialization, "
                'e.g. gym.make("SlewCrane-v1", render_mode="rgb_array")'
            )
            return None
        from .render import HumanViewer, episode_frame

        frame = episode_frame(self.state, self._maps, self._k * self.config.dt, self.task, self.target_angle)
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


def SlewCraneStopEnv(*args: Any, **kwargs: Any) -> SlewCraneEnv:
    """``SlewCraneEnv(task="stop", ...)``: ``SlewCraneStop-v0``'s env (:mod:`crane_env.tasks.stop`'s card)."""
    return SlewCraneEnv(*args, task=kwargs.pop("task", "stop"), **kwargs)


def SlewCraneMoveEnv(*args: Any, **kwargs: Any) -> SlewCraneEnv:
    """``SlewCraneEnv(task="move", ...)``: ``SlewCraneMove-v0``'s env (:mod:`crane_env.tasks.move`'s card),
    with the move's arguments ``target_angle``, ``target_angle_range``, ``overspeed_trip``."""
    return SlewCraneEnv(*args, task=kwargs.pop("task", "move"), **kwargs)
