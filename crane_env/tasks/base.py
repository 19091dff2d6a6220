"""The task interface: what varies between the start-up, the stop and the move (spec §4, §8).

An environment is the plant (eq. 16 with the torque-controlled drive, RK4's affine map over a
control step: :mod:`crane_env.simulate`) plus a :class:`Task` (dm_control's split: a task's
``initialize_episode``, ``get_observation``, ``get_reward``, ``get_termination``). Here the task
contributes only *definitions*, never a loop of its own, so that the single env
(:class:`crane_env.env.SlewCraneEnv`) and the native vector env
(:class:`crane_env.vector_env.SlewCraneVectorEnv`) share them and stay one matrix product per step:

* the episode's start (:meth:`Task.episode_angle`, :meth:`Task.initial_state`);
* the speed the crane ends at, as a fraction of the task's reference speed ``w``
  (:attr:`Task.final_speed`: the start-up's ``omega*``, 0 for the stop and the move), which the
  shared outputs (:func:`crane_env.core.layout.outputs`) measure the speed error from;
* extra affine outputs (:meth:`Task.extra_outputs`, appended to the shared ones), the extra
  observation entries among them (:attr:`Task.extra_obs`) and their roles in the shared reward
  (:class:`TaskRows`);
* the usable band and the reported yardsticks (:meth:`Task.usable`, :meth:`Task.report`, spec §4 / §8),
  through :mod:`crane_env.metrics`, the one definition of every yardstick.

**The task frame.** A task with a target angle (the move) keeps the plant state with its angles
measured from the target, ``x - theta (1, 1, 1, 1, 0, ...)``: eq. 16 depends only on differences
of angles, so the step map is the same, the outputs have no ``theta`` in them and every env of a
vector env shares one map whatever its target. :meth:`Task.to_absolute` gives the plant's angles.

A new task is one new module: a subclass of :class:`Task` and its registration in
:mod:`crane_env.tasks`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import dynamics as dyn
from ..params import CraneParams

_ANGLES = np.zeros(dyn.N_TORQUE)
_ANGLES[dyn.Q] = 1.0  # a rotation of the whole crane (every angle by the same amount)
_ANGLES.setflags(write=False)


#: The shared output rows a task's signal rows may read (:meth:`Task.signal_rows`; the layout of every
#: row is :mod:`crane_env.core.layout`'s, which checks these): the speed error ``beta'/w - f`` and the
#: centre-of-momentum speed's ``v_cm/w - f``.
SPEED_ROW, VCM_ROW = 0, 23


@dataclass(frozen=True)
class ObsEntry:
    """An observation entry a task appends to the shared eleven: its name, bound and kind.

    ``zoom=False``: an affine output clipped to ``[-bound, bound]``; ``zoom=True``: ``tanh`` of an
    affine output (``bound`` is 1). ``row``: the task row it reads, counted from the first extra
    output row (:meth:`Task.extra_outputs`, then the signal rows of :meth:`Task.signal_rows`); ``None``:
    the entry's own position among the task's entries.
    """

    name: str
    bound: float
    zoom: bool = False
    definition: str = ""
    row: int | None = None


@dataclass(frozen=True)
class TaskRows:
    """The roles of a task's extra output rows in the shared reward (indices into the extra rows).

    Attributes:
        position_log: the row whose ``L(|z|)`` is the position term (``z`` in units of the 5 cm band).
        position_lin: the row whose ``|.|`` is the linear position term (1 = half a turn).
        bands: extra rows (in band units) that must all be within ``[-1, 1]`` for the usable
            bonus, besides the shared speed and offset bands (contiguous, in order).
        offsets_usable: whether the offsets ``d_g``, ``d_p`` are in the task's usable band (its
            yardstick's, :meth:`Task.band`; the move's band holds the positions instead).
        speed_band: the row (in band units) whose ``|.|`` replaces the shared speed error's in the band
            (manual mode's speed error to the operator's set-point), or ``None``.
        segment_end: a signal row that is 1 at a control step where a segment of the episode ends
            (the aligned reward settles each segment there: manual mode), or ``None`` (one segment).
        horizon: with ``segment_end``, the signal row holding the episode's length [steps].
    """

    position_log: int | None = None
    position_lin: int | None = None
    bands: tuple[int, ...] = ()
    offsets_usable: bool = True
    speed_band: int | None = None
    segment_end: int | None = None
    horizon: int | None = None


NO_ROWS = TaskRows()


class Task:
    """Base class of the tasks (see the module docstring). Subclasses are frozen dataclasses.

    Class attributes a task sets:
        name: short name (``"start"``, ``"stop"``, ``"move"``).
        final_speed: the crane's speed at the end, as a fraction of the reference speed ``w``.
        extra_obs: observation entries appended to the shared eleven (rows ``0..len-1`` of
            :meth:`extra_outputs`).
        rows: :class:`TaskRows`, the extra rows' roles in the reward.
        option_keys: the ``reset(options=...)`` keys the task reads.
        episode_seconds: the default episode length [s] (training).
        reward_defaults: the task's default reward weights (overrides of
            :class:`~crane_env.core.reward.RewardConfig`'s defaults: the ``v0`` reward).
        aligned_reward: the task's overrides of the aligned reward's preset
            (:meth:`~crane_env.core.reward.RewardConfig.aligned`, the ``-v1`` ids'): the move's
            potential scale.
        env_id: the registered id of its env (``SlewCrane<Name>-v0``; ``<Name>Random`` draws the plant).
    """

    name: ClassVar[str] = "task"
    final_speed: ClassVar[float] = 1.0
    extra_obs: ClassVar[tuple[ObsEntry, ...]] = ()
    rows: ClassVar[TaskRows] = NO_ROWS
    option_keys: ClassVar[tuple[str, ...]] = ()
    episode_seconds: ClassVar[float] = 20.0
    reward_defaults: ClassVar[dict[str, float]] = {}
    aligned_reward: ClassVar[dict[str, float]] = {}
    #: Figures reported but not yardsticks to beat (spec §4: the start-up's ``t95``).
    reported_only: ClassVar[tuple[str, ...]] = ()
    #: Whether the task ends at a target angle (the move: its LP plan and its bands hold ``beta``).
    target_position: ClassVar[bool] = False
    #: The task's speed limit ``beta' <= speed_limit w`` at every control step (the move's), or ``None``.
    speed_limit: ClassVar[float | None] = None

    #: The task's signals per step (exogenous inputs, such as an operator's set-point): their names.
    #: A task with signals draws their course per episode (:meth:`start_signals`) and says their
    #: values at each control step (:meth:`signals`); :meth:`signal_rows` turns them into rows that
    #: follow the extra output rows (the observation and the reward read them as any other row).
    signal_names: ClassVar[tuple[str, ...]] = ()

    def start_signals(self, options: Mapping[str, Any], rng: np.random.Generator, dt: float) -> Any:
        """The course of an episode's signals on the control grid ``dt`` [s] (drawn with ``rng`` after
        the plant and the target, or given by ``options``: :attr:`option_keys`), ``None`` without
        signals."""
        return None

    def episode_steps(self, course: Any) -> int | None:
        """The length [control steps] of the episode whose signals' course is ``course`` (manual mode:
        its profile's), or ``None``: the env's ``episode_seconds``."""
        return None

    def for_episode(self, course: Any) -> Task:
        """The task bound to one episode's signals' course (its yardsticks read it): itself by default."""
        return self

    def signals(self, course: Any, k: int) -> tuple[float, ...]:
        """The signals' values after ``k`` control steps of the episode whose course is ``course``."""
        return ()

    def signal_rows(self, y: Any, s: Any, xp: Any) -> list[Any]:
        """The rows of the signals ``s`` (one value per signal: floats for one env, rows for ``N``)
        given the outputs ``y`` (evaluated as :mod:`crane_env.core.ops` says): the signals themselves by
        default; a task may derive rows from both (the speed error to an operator's set-point)."""
        return list(s)

    def trip_level(self) -> float | None:
        """The speed error (output row 0, ``beta'/w - final_speed``) above which an episode ends
        (the drive's overspeed protection trips), or ``None`` (no trip: the default of every task)."""
        return None

    env_id: ClassVar[str] = ""

    @classmethod
    def random_env_id(cls) -> str:
        """The id of the env that draws the plant at each reset (``...Random-v0``)."""
        return cls.env_id.replace("-v0", "Random-v0")

    @classmethod
    def informed_env_id(cls) -> str:
        """The id of the random-plant env whose observation adds the measured plant
        (``...Informed-v0``, spec §9)."""
        return cls.env_id.replace("-v0", "Informed-v0")

    #: The ``-v1`` ids' arguments besides the aligned reward (spec §11; the move's overspeed trip).
    v1_kwargs: ClassVar[dict[str, Any]] = {}

    @classmethod
    def env_versions(cls) -> dict[str, dict[str, Any]]:
        """The registered versions of the task's ids and their arguments: ``v1`` (the aligned reward
        of spec §11, :mod:`crane_env.core.account`) and ``v0`` (deprecated: the first reward)."""
        return {"v0": {"reward": "v0"}, "v1": dict(cls.v1_kwargs)}

    @staticmethod
    def in_version(env_id: str, version: str) -> str:
        """``env_id`` (a ``-v0`` id) in ``version`` (``"v1"``, ...): the one rule of the ids' versions."""
        return env_id.replace("-v0", f"-{version}")

    @classmethod
    def versioned_ids(cls, version: str) -> dict[str, dict[str, Any]]:
        """The registered ids of ``version`` (``"v1"``, ...) with their constructor arguments (the
        version's and the variant's; the task's name aside), ``{}`` if the task has no such version."""
        if version not in cls.env_versions():
            return {}
        extra = cls.env_versions()[version]
        return {cls.in_version(i, version): {**extra, **kw} for i, kw in cls.env_variants().items()}

    @classmethod
    def env_variants(cls) -> dict[str, dict[str, bool]]:
        """The registered env ids of the task and their constructor arguments: nominal, random, informed."""
        return {
            cls.env_id: {},
            cls.random_env_id(): {"randomize": True},
            cls.informed_env_id(): {"randomize": True, "informed": True},
        }

    @property
    def segmented(self) -> bool:
        """Whether an episode is a run of segments, each settled and judged on its own (manual mode:
        :attr:`TaskRows.segment_end`)."""
        return self.rows.segment_end is not None

    @property
    def draws_target(self) -> bool:
        """Whether each episode draws its target angle (the move without a fixed ``target_angle``)."""
        return False

    # ------------------------------------------------------------------ the episode
    def episode_angle(self, options: Mapping[str, Any], rng: np.random.Generator) -> float:
        """The target angle of an episode [rad] (the task frame's origin; 0 without one).

        Reads :attr:`option_keys` from ``options`` (already checked for unknown keys); draws with ``rng``.
        """
        return 0.0

    def initial_state(self, p: CraneParams, w: float, theta: float = 0.0) -> np.ndarray:
        """The plant state ``(9,)`` at the episode's start, in the task frame."""
        raise NotImplementedError

    def to_absolute(self, x: np.ndarray, theta: float | np.ndarray) -> np.ndarray:
        """Plant states ``(..., 9)`` of the task frame with their absolute angles."""
        theta = np.asarray(theta, dtype=np.float64)
        return x if not np.any(theta) else x + theta[..., None] * _ANGLES

    def from_absolute(self, x: np.ndarray, theta: float | np.ndarray) -> np.ndarray:
        """The inverse of :meth:`to_absolute`."""
        return self.to_absolute(x, -np.asarray(theta, dtype=np.float64))

    # ------------------------------------------------------------------ outputs
    @property
    def n_extra(self) -> int:
        """The number of extra output rows."""
        return 0

    def extra_outputs(self, x: np.ndarray, p: CraneParams, w: float) -> np.ndarray:
        """Extra affine outputs ``(..., n_extra)`` of task-frame states ``x`` ``(..., 9)``."""
        return np.zeros((*np.shape(x)[:-1], 0))

    def beta_from_extra(self, extra: np.ndarray, p: CraneParams) -> np.ndarray:
        """The task-frame slew angle from the observation's extra entries (0: not observed)."""
        return np.zeros(np.shape(extra)[:-1])

    # ------------------------------------------------------------------ yardsticks
    def band(self, rollout, p: CraneParams, w: float, theta: float) -> tuple[np.ndarray, list[np.ndarray]]:
        """The usable band's quantities of an absolute rollout: the speed error ``beta' - final_speed w``
        [rad/s] and the positions [m] that must stay within 5 cm (spec §4 / §8)."""
        return rollout.beta_d - self.final_speed * w, [rollout.d_g, rollout.d_p]

    def report(self, rollout, p: CraneParams, w: float, theta: float) -> dict[str, np.ndarray]:
        """The task's reported extras (``t95``, the stopping angle, the peak speed), as arrays."""
        return {}

    def segments(self, rollout, p: CraneParams, w: float, theta: float) -> list[dict[str, float]] | None:
        """Per segment of an episode whose course is bound (:meth:`for_episode`), its ``level_from``,
        ``level_to`` and ``settle_time_s`` (manual mode, spec §10), or ``None``: one segment, the episode."""
        return None

    #: The tail [s] the shared yardsticks read (``time_to_usable``'s final run, the residual sway), or
    #: ``None``: spec §4's 10 s (manual mode: its segments' last second).
    tail: ClassVar[float | None] = None

    #: Units of :meth:`report`'s entries, in reporting order; ``first``: reported before the shared ones.
    report_units: ClassVar[dict[str, str]] = {}
    report_first: ClassVar[bool] = False

    def min_time(self, p: CraneParams, w: float, theta: float, torque: float) -> float:
        """A lower bound on the task's duration [s] with the drive's torque within ``torque``: the
        rigid crane's (the LP's bisection starts there)."""
        raise NotImplementedError

    def horizon(self, p: CraneParams, w: float, theta: float) -> float:
        """The default evaluation horizon [s]: at least 10 s after the slowest sensible controller
        is usable (spec §4: 40 s)."""
        return 40.0


def rigid_inertia(p: CraneParams) -> float:
    """The rigid crane's inertia about the slewing axis, ``J0 + J + (m1 + m) rho^2`` [kg m^2] (the
    trace of eq. 16's ``Mq``)."""
    Mq, _, _ = p.matrices()
    return float(np.trace(Mq))


def angle_value(name: str, value: Any, low: float = 0.0, high: float = 360.0) -> float:
    """A target angle in degrees as radians: a finite number in ``(low, high]``; else ``ValueError``."""
    if isinstance(value, (bool, str, bytes)):  # (no parsing of "90": a number is asked for)
        raise ValueError(f"{name} must be a number of degrees in ({low:g}, {high:g}], got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} must be a number of degrees in ({low:g}, {high:g}], got {value!r}"
        ) from None
    if not (math.isfinite(v) and low < v <= high):
        raise ValueError(f"{name} must be a finite number of degrees in ({low:g}, {high:g}], got {value!r}")
    return math.radians(v)
