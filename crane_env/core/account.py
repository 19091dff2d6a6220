"""The aligned reward (spec §11): time outside the usable band, shaped by a potential, settled at the end.

The task is to be usable as early as possible: its yardstick is ``time_to_usable``, the start of
the final run inside the usable band (spec §4, §8), and never usable when that run is shorter than
the last 10 s. The reward charges that time, step by step, and the episode's last step settles the
account, so that the undiscounted return *is* the yardstick:

* **per step** ``k`` (from the outputs ``y_(k-1)`` before it and ``y_k`` after it)::

      r_k = -c dt [y_(k-1) outside the band] + gamma Phi(y_k) - Phi(y_(k-1)),   Phi(y_0) := 0

  with ``c = w_outside`` (1: a second outside costs 1) and the potential (potential-based
  shaping: Ng, Harada and Russell 1999; it changes no optimal policy), in seconds, minus a
  lower bound on the time still to go (the usual choice of a potential: a heuristic's estimate)::

      Phi(y) = -(T_r min(p_lin, 2) + tau_b min(L(p_log), 2) + tau_o min(L(z_o), 2))

  ``T_r`` the rigid crane's shortest time for the whole task at full torque on the episode's plant
  (:meth:`~crane_env.tasks.base.Task.min_time`: 2.1 s for the nominal start-up; the move's for half
  a turn), ``p_lin`` the progress left as a fraction (``|v_cm/w - f|``, the speed error of the
  centre of momentum: the crane's own speed swings with the load; the move: ``|theta - beta| / pi``),
  ``p_log`` the same in band units (over 2 %; the move: the jib head's distance over 5 cm), ``z_o``
  the oscillation amplitude over a 5 cm payload swing
  (:func:`~crane_env.core.layout.oscillation_coordinates`), ``L(z) = log(1 + max(z - 1, 0)) / log(50)``
  (0 inside the band), ``tau_b = potential_band`` and ``tau_o = potential_oscillation`` [s];
  ``potential`` scales ``T_r`` (a task may set its own scale: the move's is 2,
  :attr:`~crane_env.tasks.base.Task.aligned_reward`, its ``T_r`` being half a turn's). A linear
  oscillation term (``potential_oscillation_lin`` ``= tau_ol`` [s per 1 m payload swing]) adds
  ``- tau_ol min(max(z_o - 1, 0) / 20, 5)`` (``OSC_LIN_SCALE`` = 20: a 1 m swing; capped at a 5 m
  swing, about the sway limit): ``L`` gives little gradient for damping a large swing. The aligned preset
  (:attr:`~crane_env.core.reward.RewardConfig.ALIGNED_POTENTIAL`) has ``potential`` 100,
  ``tau_b = tau_o`` = 50 s and ``tau_ol`` = 50 s: scaled for a discounted learner, which gains only
  ``(1 - gamma) Phi`` a step from it (docs/experiments.md); the undiscounted return does not depend
  on the scale.
* **the end** (``settle``): an episode cut short (the sway limit, an overspeed trip, a non-finite
  state) is charged as if it stayed outside the band to the horizon and were never usable, its
  potential dropped to its lowest; at the horizon a usable episode is charged the time it spent
  inside the band before its final entry and its last potential is refunded, so its return is
  exactly ``-c time_to_usable``; an episode that is not usable is charged ``c T`` (``T`` the
  horizon). Hence (with ``gamma = 1``, the default)::

      usable:        return = -c time_to_usable                 in [-c (T - 10 s), 0]
      never usable:  return = -c (time outside) + Phi(y_T) - c T  <= -c T
      cut short:     return <= what staying outside to the horizon returns

  so the returns rank every controller as ``time_to_usable`` does, the never usable ones below.
  With ``gamma < 1`` (the learner's own discount: the shaping is then exactly policy-invariant
  for the discounted objective) the return differs from that by ``(gamma - 1) sum Phi``.

:class:`Account` holds its constants and writes them into the step's program
(:data:`~crane_env.core.program.PROGRAM`); the compiled :func:`crane_env.core.kernels.account_step`
and :func:`~crane_env.core.kernels.account_settle` evaluate it (once for both shells: one env, or
each of ``N`` envs), with a carry per env (:data:`~crane_env.core.kernels.CARRY` entries: the
previous step's charge and potential, the steps charged, the last step outside the band, the
progress scale, and a segment account's segment start and horizon).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..metrics import TAIL
from ..params import CraneParams
from ..tasks import Task
from . import kernels
from .kernels import CARRY, EPISODE_ACCOUNT, SEGMENT_ACCOUNT
from .layout import N_OSC, N_OUT, O_OSC, O_VCM
from .program import MAX_BAND, Rows, new_program
from .reward import RewardConfig
from .step import band_rows


class Account:
    """The aligned part of the reward of weights ``cfg`` (module docstring) for ``task``, episodes of
    ``n_steps`` control steps of ``dt`` seconds.

    The carry of an env (:meth:`begin`) is an array of :data:`~crane_env.core.kernels.CARRY` floats
    (one env) or ``(CARRY, N)`` (``N`` envs, one column each), updated in place by :meth:`step`.
    """

    #: The carry's length.
    CARRY = CARRY
    #: The kind the compiled account evaluates (:data:`~crane_env.core.kernels.EPISODE_ACCOUNT`).
    KIND = EPISODE_ACCOUNT

    def __init__(self, cfg: RewardConfig, task: Task, dt: float, n_steps: int) -> None:
        self.task = task
        self.charge = cfg.w_outside * dt
        self.progress, self.t_band, self.t_osc = cfg.potential, cfg.potential_band, cfg.potential_oscillation
        self.t_osc_lin = cfg.potential_oscillation_lin
        self.gamma = cfg.gamma
        self.settles = cfg.settle
        self.graded = cfg.graded
        self.n_steps = n_steps
        self.never = cfg.w_outside * n_steps * dt  # the never-usable charge: the horizon
        # the final run must start at or before this step to last the last TAIL seconds (metrics.usable_from)
        self.last_start = math.floor((n_steps * dt - TAIL) / dt + 1e-9)
        rows = task.rows
        self.band = band_rows(task, yardstick=True)
        # the progress: the centre-of-momentum speed's error (the crane's own speed swings with the load),
        # in band units for the log term; the move's distance to go
        self._lin = O_VCM if rows.position_lin is None else N_OUT + rows.position_lin
        self._log = None if rows.position_log is None else N_OUT + rows.position_log
        self.program = new_program()
        self.fill(self.program)

    def fill(self, p: np.ndarray) -> None:
        """Write the account's constants into the step program ``p``."""
        if len(self.band) > MAX_BAND:
            raise ValueError(f"task {self.task.name!r} has more than {MAX_BAND} band rows")
        p["account"] = self.KIND
        p["charge"], p["gamma"], p["never"] = self.charge, self.gamma, self.never
        p["t_band"], p["t_osc"], p["t_osc_lin"] = self.t_band, self.t_osc, self.t_osc_lin
        p["settles"], p["graded"] = int(self.settles), int(self.graded)
        p["n_steps"], p["last_start"] = self.n_steps, self.last_start
        p["n_yband"] = len(self.band)
        p["yband"][0, : len(self.band)] = self.band
        p["lin_row"] = self._lin
        p["log_row"] = -1 if self._log is None else self._log

    @staticmethod
    def active(cfg: RewardConfig) -> bool:
        """Whether ``cfg`` has an aligned part at all."""
        return bool(cfg.w_outside or cfg.settle or Account.shaped(cfg))

    @staticmethod
    def shaped(cfg: RewardConfig) -> bool:
        """Whether ``cfg`` has a potential."""
        return bool(
            cfg.potential or cfg.potential_band or cfg.potential_oscillation or cfg.potential_oscillation_lin
        )

    @staticmethod
    def rows_read(cfg: RewardConfig, task: Task) -> tuple[int, ...]:
        """The output rows the account of ``cfg`` reads."""
        if not Account.active(cfg):
            return ()
        rows = set(band_rows(task, yardstick=True))
        if Account.shaped(cfg):
            rows |= {O_VCM, *range(O_OSC, O_OSC + N_OSC)}
            for r in (task.rows.position_lin, task.rows.position_log):
                if r is not None:
                    rows.add(N_OUT + r)
        rows |= {N_OUT + r for r in (task.rows.segment_end, task.rows.horizon) if r is not None}
        return tuple(sorted(rows))

    def time_scale(self, p: CraneParams, w: float) -> float:
        """``T_r`` of a plant ``p`` at the speed ``w``: ``potential`` times the rigid crane's shortest
        time for the whole task at full torque (the move's: half a turn) [s]."""
        if not self.progress:
            return 0.0
        theta = math.pi if self.task.target_position else 0.0
        return self.progress * self.task.min_time(p, w, theta, p.M_max)

    def lowest(self, t_r: Any) -> Any:
        """The lowest potential of an episode of progress scale ``t_r``."""
        return -kernels.CAP * (t_r + self.t_band + self.t_osc) - kernels.CAP_LIN * self.t_osc_lin

    def potential(self, y: Any, t_r: float) -> float:
        """``Phi(y)`` (module docstring) of one env's outputs ``y``, an episode of progress scale ``t_r``."""
        return kernels.potential_env(np.asarray(y, dtype=np.float64), float(t_r), self.program)

    def begin(self, y: Any, t_r: Any) -> np.ndarray:
        """The carry at an episode's start (outputs ``y``: one env's, or rows ``(k, N)``; progress scale
        ``t_r``, one per env for rows): ``Phi(y_0) := 0`` (the return is the yardstick, not the
        yardstick plus the start's potential)."""
        R = np.asarray(y, dtype=np.float64)
        if R.ndim == 1:
            c = np.zeros(CARRY)
            kernels.begin_env(R, float(t_r), self.program, c)
            return c
        C = np.zeros((CARRY, R.shape[1]))
        t = np.ascontiguousarray(np.broadcast_to(np.asarray(t_r, np.float64), R.shape[1]))
        kernels.account_begin_rows(R, t, self.program, C, np.arange(R.shape[1]))
        return C

    def step(self, y: Any, carry: np.ndarray, k: Any) -> tuple[Any, np.ndarray]:
        """The aligned reward of step ``k`` (1 on the episode's first) that ended at outputs ``y`` (one
        env's, or rows with ``k`` per env), and the carry (updated in place)."""
        R = np.asarray(y, dtype=np.float64)
        if R.ndim == 1:
            return kernels.account_env(R, self.program, carry, float(k)), carry
        out, skip = np.zeros(R.shape[1]), np.zeros(R.shape[1], np.bool_)
        steps = np.ascontiguousarray(np.broadcast_to(np.asarray(k, np.float64), out.shape))
        kernels.account_step_rows(R, self.program, carry, steps, skip, out)
        return out, carry

    def settle(self, carry: np.ndarray, k: Any, cut: Any, at_horizon: Any) -> Any:
        """What the last step adds (``0`` unless ``settle``): for an episode cut short at step ``k``
        (``cut``) the rest of the horizon outside the band, the never-usable charge and the potential
        dropped to its lowest; at the horizon (``at_horizon``, not ``cut``) the in-band time before the
        final entry and the last potential's refund if usable, else the never-usable charge."""
        if carry.ndim == 1:
            return kernels.settle_env(self.program, carry, float(k), bool(cut), bool(at_horizon))
        n = carry.shape[1]
        out = np.zeros(n)
        kernels.account_settle_rows(self.program, carry, np.arange(n), *_rows(n, k, cut, at_horizon), out)
        return out


def _rows(n: int, k: Any, cut: Any, at_horizon: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``k``, ``cut``, ``at_horizon`` as arrays of ``n`` (float64, bool, bool)."""
    return (
        np.ascontiguousarray(np.broadcast_to(np.asarray(k, np.float64), n)),
        np.ascontiguousarray(np.broadcast_to(np.asarray(cut, np.bool_), n)),
        np.ascontiguousarray(np.broadcast_to(np.asarray(at_horizon, np.bool_), n)),
    )


class SegmentAccount(Account):
    """The aligned reward of a task whose episode is a run of segments (manual mode, spec §10): each
    segment is settled as :class:`Account` settles an episode, at the step where it ends (the task's
    ``segment_end`` signal row), with its ``settle_time`` in place of ``time_to_usable`` and no tail:
    usable at its last sample, a segment has cost exactly ``c settle_time``; not usable, the time it
    spent outside the band plus its duration. The potential is 0 at every segment's start (the
    shaping telescopes within each segment). An episode cut short is charged the rest of its horizon
    outside the band, every segment left as never settled, and the potential dropped to its lowest.

    The carry adds to :class:`Account`'s the step the current segment started at and the episode's
    length [steps] (the task's ``horizon`` signal row); ``charged`` counts from the segment's start
    (:func:`crane_env.core.kernels.account_step`).
    """

    KIND = SEGMENT_ACCOUNT

    def fill(self, p: np.ndarray) -> None:
        super().fill(p)
        p["end_row"] = N_OUT + self.task.rows.segment_end
        p["horizon_row"] = N_OUT + self.task.rows.horizon


def make_account(cfg: RewardConfig, task: Task, dt: float, n_steps: int) -> Account:
    """The :class:`Account` of ``task`` (a :class:`SegmentAccount` if its episodes are runs of segments)."""
    cls = SegmentAccount if task.segmented else Account
    return cls(cfg, task, dt, n_steps)


class Accounts:
    """The accounts of a vector env's ``n`` envs: the :class:`Account` of its ``config`` (an
    :class:`~crane_env.core.config.EnvConfig`), the env's evaluation of the step's definitions
    ``rows`` (:class:`~crane_env.core.program.Rows`) and the carry ``(CARRY, n)``."""

    def __init__(self, config: Any, n: int, rows: Rows) -> None:
        self.config = config
        self.account: Account = config.account()
        self.rows = rows
        self.carry = np.zeros((CARRY, n))
        self._scales: dict[tuple[Any, float], float] = {}

    @classmethod
    def of(cls, config: Any, n: int, rows: Rows) -> Accounts | None:
        """The accounts, or ``None`` if ``config``'s reward has no aligned part."""
        return cls(config, n, rows) if Account.active(config.reward_config) else None

    def open(self, idx: np.ndarray, R: np.ndarray, maps: Any) -> None:
        """Open the accounts of envs ``idx`` at their start rows ``R`` ``(rows, len(idx))``; ``maps[i]``:
        env ``i``'s :class:`~crane_env.core.maps.TaskMaps` (its plant and speed give its progress scale)."""
        t_r = np.array([self._scale(maps[i]) for i in idx.tolist()])
        self.rows.account_begin(np.asarray(R, np.float64), t_r, self.carry, np.asarray(idx, np.int64))

    def _scale(self, m: Any) -> float:
        key = (m.params, m.target_speed)
        if key not in self._scales:
            if len(self._scales) > 4096:
                self._scales.clear()
            self._scales[key] = self.account.time_scale(*key)
        return self._scales[key]

    def step(
        self, R: np.ndarray, steps: np.ndarray, restarting: Any, non_finite: np.ndarray, maps: Any
    ) -> np.ndarray:
        """The step's aligned rewards at rows ``R`` after ``steps``; a blown-up env's account stays at its
        last finite step (its reward here 0, as the single env's), ``restarting`` envs' open anew."""
        a = self.rows.account_step(R, self.carry, steps, non_finite)
        if restarting is not None:
            self.open(restarting, R[:, restarting], maps)
        return a

    def settle(
        self, idx: np.ndarray, steps: np.ndarray, cut: np.ndarray, at_horizon: np.ndarray
    ) -> np.ndarray:
        """:meth:`Account.settle` of the envs ``idx`` (``steps``, ``cut``, ``at_horizon``: of every env)."""
        return self.rows.account_settle(self.carry, idx, steps, cut, at_horizon)


__all__ = ["Account", "Accounts", "SegmentAccount", "make_account"]
