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
  ``potential`` scales ``T_r``. A linear oscillation term (``potential_oscillation_lin``
  ``= tau_ol`` [s per 1 m payload swing]) adds ``- tau_ol min(max(z_o - 1, 0) / 20, 5)``
  (``OSC_LIN_SCALE`` = 20: a 1 m swing; capped at a 5 m swing, about the sway limit): ``L`` gives
  little gradient for damping a large swing. The aligned preset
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

:class:`Account` evaluates it on one env's floats (:data:`~crane_env.core.ops.SCALAR`) and on rows
of ``N`` envs (:data:`~crane_env.core.ops.ROWS`), with a carry per env: the previous step's
inside flag and potential, the steps charged and the last step outside the band.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..metrics import SPEED_TOL, TAIL
from ..params import CraneParams
from ..tasks import Task
from .layout import N_OSC, N_OUT, O_OSC, O_VCM, OSC_LIN_SCALE
from .ops import ROWS, SCALAR
from .reward import RewardConfig
from .step import band_function, band_rows

#: The cap of each of the potential's terms: twice their value at the start's standstill (a cap
#: reached at rest would leave a learner there with no gradient).
_CAP = 2.0
#: ``L``'s normaliser: ``log(1 + 49)``, 1 for the start-up's speed error at standstill (50 band units).
_LOG_NORM = math.log(50.0)
_INV_LOG_NORM = 1.0 / _LOG_NORM
#: The cap of the optional linear oscillation term, in 1 m payload swings (about the sway limit).
_CAP_LIN = 5.0


class Account:
    """The aligned part of the reward of weights ``cfg`` (module docstring) for ``task``, episodes of
    ``n_steps`` control steps of ``dt`` seconds, evaluated with ``xp``.

    The carry of an env is ``(out, phi, charged, last_out, t_r)``: the charge of a step from the last
    outputs (:meth:`outside`), their potential, the steps charged so far, the last step index outside the band
    and the episode's progress scale ``T_r`` (:meth:`time_scale` of its plant) (python floats for
    one env, arrays of ``N`` for ``N`` envs).
    """

    #: The carry's length.
    CARRY = 5

    def __init__(self, cfg: RewardConfig, task: Task, dt: float, n_steps: int, xp: Any = SCALAR) -> None:
        self.xp = xp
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
        self.band = band_function(task, xp, yardstick=True)
        rows = task.rows
        # the progress: the centre-of-momentum speed's error (the crane's own speed swings with the load),
        # in band units for the log term; the move's distance to go
        self._lin = O_VCM if rows.position_lin is None else N_OUT + rows.position_lin
        self._log = None if rows.position_log is None else N_OUT + rows.position_log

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
        return -_CAP * (t_r + self.t_band + self.t_osc) - _CAP_LIN * self.t_osc_lin

    def potential(self, y: Any, t_r: Any) -> Any:
        """``Phi(y)`` (module docstring) of an episode of progress scale ``t_r``."""
        xp = self.xp
        a_lin = xp.abs(y[self._lin])
        z = a_lin * (1.0 / SPEED_TOL) if self._log is None else xp.abs(y[self._log])
        z_o = xp.norm(y[O_OSC : O_OSC + N_OSC])
        # phi = min(a_lin, cap) t_r + L(z) t_band + L(z_o) t_osc (rows: each term new, summed in place)
        phi = xp.minimum(a_lin, _CAP)
        phi *= t_r
        log = xp.excess_log(z, _INV_LOG_NORM, _CAP)
        log *= self.t_band
        phi += log
        osc = xp.excess_log(z_o, _INV_LOG_NORM, _CAP)
        osc *= self.t_osc
        phi += osc
        if self.t_osc_lin:
            osc_lin = xp.excess(z_o, 1.0 / OSC_LIN_SCALE, _CAP_LIN)
            osc_lin *= self.t_osc_lin
            phi += osc_lin
        phi *= -1.0
        return phi

    def outside(self, level: Any) -> Any:
        """The charge, in steps, of a step that starts at the band level ``level`` (the largest error in
        band units): 1 outside the band, 0 inside; ``graded``: ``min(L(level), 1)`` (a step just outside
        the band costs little of it; the settlement still makes the return ``-time_to_usable``)."""
        xp = self.xp
        if self.graded:
            return xp.excess_log(level, _INV_LOG_NORM, 1.0)
        if xp is SCALAR:
            return 0.0 if level <= 1.0 else 1.0
        return (level > 1.0) * 1.0

    def begin(self, y: Any, t_r: Any) -> tuple[Any, ...]:
        """The carry at an episode's start (outputs ``y``, progress scale ``t_r``): ``Phi(y_0) := 0`` (the
        return is the yardstick, not the yardstick plus the start's potential)."""
        level = self.band(y)
        out = self.outside(level)
        if self.xp is SCALAR:
            return out, 0.0, 0.0, -1.0 if level <= 1.0 else 0.0, t_r
        n = level.shape[0]
        return out, self.xp.zeros(n), self.xp.zeros(n), ROWS.where(level <= 1.0, -1.0, 0.0), t_r

    def step(self, y: Any, carry: tuple[Any, ...], k: Any) -> tuple[Any, tuple[Any, ...]]:
        """The aligned reward of step ``k`` (1 on the episode's first) that ended at outputs ``y``, and
        the new carry."""
        out_prev, phi_prev, charged, last_out, t_r = carry
        level = self.band(y)
        phi = self.potential(y, t_r)
        r = phi * self.gamma - phi_prev - out_prev * self.charge
        if self.xp is SCALAR:
            return r, (
                self.outside(level),
                phi,
                charged + out_prev,
                last_out if level <= 1.0 else float(k),
                t_r,
            )
        return r, (self.outside(level), phi, charged + out_prev, ROWS.where(level <= 1.0, last_out, k), t_r)

    def settle(self, carry: tuple[Any, ...], k: Any, cut: Any, at_horizon: Any) -> Any:
        """What the last step adds (``0`` unless ``settle``): for an episode cut short at step ``k``
        (``cut``) the rest of the horizon outside the band, the never-usable charge and the potential
        dropped to its lowest; at the horizon (``at_horizon``, not ``cut``) the in-band time before the
        final entry and the last potential's refund if usable, else the never-usable charge."""
        if not self.settles:
            return 0.0
        _, phi, charged, last_out, t_r = carry
        c, g = self.charge, self.gamma
        crashed = -c * (self.n_steps - k) - self.never + g * (self.lowest(t_r) - phi)
        start = last_out + 1.0
        if self.xp is SCALAR:
            if cut:
                return crashed
            if not at_horizon:
                return 0.0
            return -c * (start - charged) - g * phi if start <= self.last_start else -self.never
        where = ROWS.where
        ended = where(start <= self.last_start, -c * (start - charged) - g * phi, -self.never)
        return where(cut, crashed, where(at_horizon, ended, 0.0))


class SegmentAccount(Account):
    """The aligned reward of a task whose episode is a run of segments (manual mode, spec §10): each
    segment is settled as :class:`Account` settles an episode, at the step where it ends (the task's
    ``segment_end`` signal row), with its ``settle_time`` in place of ``time_to_usable`` and no tail:
    usable at its last sample, a segment has cost exactly ``c settle_time``; not usable, the time it
    spent outside the band plus its duration. The potential is 0 at every segment's start (the
    shaping telescopes within each segment). An episode cut short is charged the rest of its horizon
    outside the band, every segment left as never settled, and the potential dropped to its lowest.

    The carry adds to :class:`Account`'s the step the current segment started at and the episode's
    length [steps] (the task's ``horizon`` signal row); ``charged`` counts from the segment's start.
    """

    CARRY = 7

    def __init__(self, cfg: RewardConfig, task: Task, dt: float, n_steps: int, xp: Any = SCALAR) -> None:
        super().__init__(cfg, task, dt, n_steps, xp)
        self._end = N_OUT + task.rows.segment_end
        self._horizon = N_OUT + task.rows.horizon

    def begin(self, y: Any, t_r: Any) -> tuple[Any, ...]:
        zero = 0.0 if self.xp is SCALAR else self.xp.zeros(len(t_r))
        return (*super().begin(y, t_r), zero, y[self._horizon] * 1.0)

    def step(self, y: Any, carry: tuple[Any, ...], k: Any) -> tuple[Any, tuple[Any, ...]]:
        out_prev, phi_prev, charged, last_out, t_r, seg, horizon = carry
        level = self.band(y)
        phi = self.potential(y, t_r)
        charged = charged + out_prev
        c, g = self.charge, self.gamma
        inside = level <= 1.0
        out = self.outside(level)
        if self.xp is SCALAR:
            if y[self._end] > 0.5:  # a new segment starts at sample k: settle the last, potential 0
                r = -phi_prev - out_prev * c + self._settled(last_out, seg, charged, k)
                return r, (out, 0.0, 0.0, k - 1.0 if inside else float(k), t_r, float(k), horizon)
            r = phi * g - phi_prev - out_prev * c
            return r, (out, phi, charged, last_out if inside else float(k), t_r, seg, horizon)
        where = ROWS.where
        end = y[self._end] > 0.5
        ended = self._settled(last_out, seg, charged, k)
        r = where(end, -phi_prev - out_prev * c + ended, phi * g - phi_prev - out_prev * c)
        last = where(inside, where(end, k - 1.0, last_out), k)
        return r, (
            out,
            where(end, 0.0, phi),
            where(end, 0.0, charged),
            last,
            t_r,
            where(end, k, seg),
            horizon,
        )

    def _settled(self, last_out: Any, seg: Any, charged: Any, k: Any) -> Any:
        """The settlement of the segment that ends at step ``k`` (its samples ``seg .. k-1``, ``charged``
        of them charged, ``last_out`` the last outside the band): usable at its last sample, its in-band
        time before its final entry (so that it has cost ``c settle_time``); else its duration (never
        settled)."""
        if not self.settles:
            return 0.0
        usable = last_out < k - 1.0
        ended, never = -self.charge * (last_out + 1.0 - seg - charged), -self.charge * (k - seg)
        if self.xp is SCALAR:
            return ended if usable else never
        return ROWS.where(usable, ended, never)

    def settle(self, carry: tuple[Any, ...], k: Any, cut: Any, at_horizon: Any) -> Any:
        """What the last step adds: for an episode cut short at step ``k`` the rest of its horizon
        outside the band, every segment from the current one on never settled, the potential dropped
        to its lowest; else 0 (each segment was settled where it ended)."""
        if not self.settles:
            return 0.0
        _, phi, _, _, t_r, seg, horizon = carry
        c = self.charge
        crashed = -c * (horizon - k) - c * (horizon - seg) + self.gamma * (self.lowest(t_r) - phi)
        if self.xp is SCALAR:
            return crashed if cut else 0.0
        return ROWS.where(cut, crashed, 0.0)


def make_account(cfg: RewardConfig, task: Task, dt: float, n_steps: int, xp: Any = SCALAR) -> Account:
    """The :class:`Account` of ``task`` (a :class:`SegmentAccount` if its episodes are runs of segments)."""
    cls = SegmentAccount if task.segmented else Account
    return cls(cfg, task, dt, n_steps, xp)


class Accounts:
    """The accounts of a vector env's ``n`` envs: the :class:`Account` of its ``config`` (an
    :class:`~crane_env.core.config.EnvConfig`) on rows, and the carry arrays."""

    def __init__(self, config: Any, n: int) -> None:
        self.config = config
        self.account: Account = config.account(ROWS)
        self.carry = tuple(np.zeros(n) for _ in range(self.account.CARRY))
        self._scales: dict[tuple[Any, float], float] = {}

    @classmethod
    def of(cls, config: Any, n: int) -> Accounts | None:
        """The accounts, or ``None`` if ``config``'s reward has no aligned part."""
        return cls(config, n) if Account.active(config.reward_config) else None

    def __getstate__(self) -> dict[str, Any]:  # (the account's band function is a closure)
        return {"config": self.config, "carry": self.carry}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.config, self.carry, self._scales = state["config"], state["carry"], {}
        self.account = self.config.account(ROWS)

    def open(self, idx: np.ndarray, R: np.ndarray, maps: Any) -> None:
        """Open the accounts of envs ``idx`` at their start rows ``R`` ``(rows, len(idx))``; ``maps[i]``:
        env ``i``'s :class:`~crane_env.core.maps.TaskMaps` (its plant and speed give its progress scale)."""
        t_r = np.array([self._scale(maps[i]) for i in idx.tolist()])
        for part, value in zip(self.carry, self.account.begin(R, t_r), strict=True):
            part[idx] = value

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
        a, carry = self.account.step(R, self.carry, steps)
        if not non_finite.any():  # (the step's carry, new arrays or the old ones passed on: taken as it is)
            self.carry = carry
        else:
            for part, value in zip(self.carry, carry, strict=True):
                np.copyto(part, value, where=~non_finite)
            a[non_finite] = 0.0
        if restarting is not None:
            self.open(restarting, R[:, restarting], maps)
        return a

    def settle(self, steps: np.ndarray, cut: np.ndarray, at_horizon: np.ndarray) -> np.ndarray:
        """:meth:`Account.settle` of every env."""
        return self.account.settle(self.carry, steps, cut, at_horizon)


__all__ = ["Account", "Accounts", "SegmentAccount", "make_account"]
