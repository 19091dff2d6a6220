"""Manual mode's baselines (spec §10): the operator drives with a speed set-point, the controller damps.

Each reads the operator's set-point ``w_op`` off the observation (entry 11, ``set_point = w_op / w``,
:mod:`crane_env.tasks.manual`): causal, it learns of a change at the control step the operator makes
it, and never sees the next one. Its memory (SB3's recurrent ``state``) starts with the last set-point
it saw (0 at the start: rest, eq. 17), so that a change is the step where the observation's differs.

==========  ==========================================================================================
name        controller
==========  ==========================================================================================
direct      the set-point ramped at the rigid crane's full-torque acceleration ``(M_max - M0) / J_tot``
            (up and down) through the shapers' motor-speed PI (:func:`~agents.baselines.shapers.pi_law`),
            no sway damping: a crane without anti-sway, :class:`SetPointSpeed`
zv/zvd      the same ramped set-point input-shaped for the PI loop's two pendulum modes (the shapers of
            :mod:`~agents.baselines.shapers`), through the same PI, :class:`SetPointSpeed`
lqr         speed servo with sway feedback: the cycles' LQR (a regulator around a steady motion)
            around steady slewing at the current set-point (eq. 16 is linear), with the stop's tuned
            weights (:data:`MANUAL_LOG_WEIGHTS`), :class:`SetPointLQR`
replan      at each change the LP from the current state to the steady state at the new set-point
            (:func:`crane_env.limit.replan`) tracked with the ``tracking`` baseline's LQR feedback
            (:func:`~agents.baselines.lqr.track_law`), :class:`Replan`
==========  ==========================================================================================

The ramped set-point of ``direct``/``zv``/``zvd`` is a rate limiter's output (:class:`RampedSetPoint`):
piecewise linear, a sum of slope changes (kinks) ``ds_j max(t - tau_j, 0)``; shaping it convolves each
kink with the shaper's impulses, so the shaped reference is known in closed form at any time from the
kinks still inside the shaper's span (older ones are merged into a linear base). A change that comes
while the ramp is still running restarts it from where the ramp is (the drawn profiles' segments of
8-15 s are longer than any ramp, 2.1 s at most on the nominal plant).

Sensors (spec §9): ``direct``/``zv``/``zvd`` read the motor speed off the observation as it comes, as
the shapers do; ``lqr`` and ``replan`` put a steady-state Kalman filter in front of their gain when the
sensors are not ideal (:func:`~agents.baselines.observer.observer_for`). The set-point itself is the
operator's signal, exact.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from crane_env import CraneParams
from crane_env.core.layout import OBS_DIM
from crane_env.limit import from_state, replan, segment_limit
from crane_env.tasks.manual import ManualTask

from ..base import Controller
from .linear import relative_state, total_inertia
from .lqr import INTEGRATION_ZONE, STOP_LOG_WEIGHTS, Reference, lqr_gain, lqr_law, track_law
from .observer import observer_for
from .shapers import SHAPERS, convolve, pendulum_modes, pi_law

#: The observation's column of the set-point ``w_op / w`` (spec §10: entry 11).
SET_POINT = OBS_DIM + [e.name for e in ManualTask.extra_obs].index("set_point")
#: A set-point that differs from the last one seen by more than this fraction of ``w`` is a change
#: (the observation is float32).
CHANGE_TOL = 1e-6
#: The kinks a :class:`RampedSetPoint` keeps (each change adds at most two; a kink is merged once the
#: shaper's last impulse has passed it).
KINKS = 16
#: The re-plans a :class:`Replan` keeps, by start state and set-point (a re-plan is deterministic).
DESIGN_CACHE = 64
#: The LQR weights of manual mode's ``lqr`` (and of ``replan``'s feedback): the stop's
#: (:data:`~agents.baselines.lqr.STOP_LOG_WEIGHTS`, tuned by ``tune_lqr`` for the stop, min-max over its
#: tuning plants). Measured on the nominal plant over the profiles of reset seeds 100-107 (40 segments,
#: not the report's seeds): ``settle_time / limit`` median / 90th percentile / max 1.04 / 1.07 / 1.68 (the
#: 1.68: the two steps 0 -> 1; every other step within 1.07); the start-up's weights both ways 1.38 / 1.45
#: / 1.49; the start-up's up and the stop's down 1.27 / 1.37 / 1.41.
MANUAL_LOG_WEIGHTS = STOP_LOG_WEIGHTS


def steady_motions(p: CraneParams, speed: np.ndarray) -> np.ndarray:
    """The relative coordinates ``(n, 8)`` of steady slewing at the speeds ``speed`` ``(n,)`` [rad/s]
    under ``M0`` (:func:`~agents.baselines.linear.steady_motion`, batched)."""
    s = np.asarray(speed, dtype=np.float64)
    out = np.zeros((s.size, 8))
    out[:, 0], out[:, 7] = p.M0 / p.c, p.M0
    out[:, 3:7] = s[:, None]
    return out


class SetPointController(Controller):
    """Base of manual mode's baselines: a torque law that reads the operator's set-point off the
    observation (:data:`SET_POINT`) and keeps the last one seen as its first memory entry [rad/s]."""

    tasks = ("manual",)

    def set_point(self, obs: np.ndarray) -> np.ndarray:
        """The operator's set-point ``w_op`` [rad/s] ``(n,)`` from observations ``(n, obs_dim)``."""
        return obs[:, SET_POINT] * self.target_speed

    def changed(self, level: np.ndarray, last: np.ndarray) -> np.ndarray:
        """Where the set-point ``level`` differs from the ``last`` one seen (both [rad/s])."""
        return np.abs(level - last) > CHANGE_TOL * self.target_speed


# --------------------------------------------------------------------------- the ramped set-point
class RampedSetPoint:
    """A rate-limited set-point, shaped by an impulse sequence, evaluated in closed form.

    The unshaped reference ``r(t) = c_u + s t + sum_j ds_j max(t - tau_j, 0)`` follows each new set-point
    at the acceleration ``accel`` from where it is; the shaped one is ``y(t) = sum_i A_i r(t - t_i)``, i.e.
    ``c_y + s t + sum_j ds_j sum_i A_i max(t - t_i - tau_j, 0)``. Its memory per env (:attr:`n_memory`
    columns): ``c_u, c_y, s``, then :data:`KINKS` kink times ``tau`` [s] and slope changes ``ds``
    [rad/s^2] (0: a free slot).

    Args:
        accel: the ramp's acceleration, up and down [rad/s^2].
        shaper: ``(amplitudes, times [s])`` (``None``: no shaping, the ramp itself).
    """

    def __init__(self, accel: float, shaper: tuple[np.ndarray, np.ndarray] | None = None):
        A, t = (np.ones(1), np.zeros(1)) if shaper is None else shaper
        self.accel = float(accel)
        self.A, self.t = np.asarray(A, dtype=np.float64), np.asarray(t, dtype=np.float64)
        self.span = float(self.t[-1])  # the last impulse's delay [s]
        self.mean_delay = float(self.A @ self.t)  # sum_i A_i t_i
        self.n_memory = 3 + 2 * KINKS

    def _parts(self, R: np.ndarray):
        return R[:, 0], R[:, 1], R[:, 2], R[:, 3 : 3 + KINKS], R[:, 3 + KINKS :]

    def value(self, t: np.ndarray, R: np.ndarray, shaped: bool = True) -> np.ndarray:
        """The reference [rad/s] at the times ``t`` ``(n,)`` [s] from the memory ``R`` ``(n, n_memory)``:
        shaped, or (``shaped=False``) the rate limiter's output itself."""
        c_u, c_y, s, tau, ds = self._parts(R)
        if not shaped:
            return c_u + s * t + np.sum(ds * np.maximum(t[:, None] - tau, 0.0), axis=1)
        lag = t[:, None, None] - tau[:, :, None] - self.t
        return c_y + s * t + np.sum(ds[:, :, None] * self.A * np.maximum(lag, 0.0), axis=(1, 2))

    def update(self, t: np.ndarray, level: np.ndarray, changed: np.ndarray, R: np.ndarray) -> np.ndarray:
        """The memory at the times ``t`` ``(n,)`` [s] (a copy): the kinks the shaper has passed merged into
        the base, and where ``changed``, a new ramp from the rate limiter's present value to ``level``
        [rad/s] (a running ramp's pending end dropped)."""
        R = R.copy()
        _, _, _, tau, ds = self._parts(R)  # (views into R)
        done = (ds != 0.0) & (t[:, None] - tau >= self.span)
        merged = np.where(done, ds, 0.0)
        R[:, 0] -= np.sum(merged * tau, axis=1)
        R[:, 1] -= np.sum(merged * (tau + self.mean_delay), axis=1)
        R[:, 2] += merged.sum(axis=1)
        ds[done] = 0.0
        for i in np.flatnonzero(changed):
            now = R[i : i + 1]
            ds[i, tau[i] > t[i]] = 0.0  # a running ramp's end: the new ramp starts from where it is
            r = float(self.value(t[i : i + 1], now, shaped=False)[0])
            slope = float(R[i, 2] + ds[i].sum())
            step = float(level[i]) - r
            new = float(np.sign(step)) * self.accel
            kinks = [(t[i], new - slope)] if new != slope else []
            if new != 0.0:
                kinks.append((t[i] + abs(step) / self.accel, -new))
            free = np.flatnonzero(ds[i] == 0.0)
            if len(free) < len(kinks):
                raise ValueError(
                    f"the set-point changes too often for the shaper's memory ({KINKS} kinks within "
                    f"{self.span:.2f} s)"
                )
            for j, (when, change) in zip(free, kinks, strict=False):
                tau[i, j], ds[i, j] = when, change
        return R


class SetPointSpeed(SetPointController):
    """The ramped (``direct``) or input-shaped (``zv``, ``zvd``) set-point through the motor-speed PI.

    ``M_cmd = M0 + J_tot a_ref + kp (w_ref - alpha') + ki I`` (:func:`~agents.baselines.shapers.pi_law`),
    ``w_ref`` the reference of :class:`RampedSetPoint` at the period's start and ``a_ref`` its mean
    acceleration over the period. The PI is the shapers' (``kp = J_tot bandwidth``, ``ki = kp bandwidth /
    4``) and the shapers cancel the PI loop's two pendulum modes
    (:func:`~agents.baselines.shapers.pendulum_modes`), as
    :class:`~agents.baselines.shapers.ShapedSpeedController`'s do.

    Args:
        kind: ``"direct"`` (no shaping), ``"zv"`` or ``"zvd"`` (also ``"ei"``).
        bandwidth: the speed loop's bandwidth [rad/s].
        accel_fraction: the ramp's acceleration as a fraction of ``(M_max - M0) / J_tot`` (spec §10: 1,
            the rigid crane's under full torque; up and down).
    """

    def __init__(
        self,
        kind: str = "direct",
        params: CraneParams | None = None,
        bandwidth: float = 0.5,
        accel_fraction: float = 1.0,
        **kwargs,
    ):
        super().__init__(params, **kwargs)
        if kind != "direct" and kind not in SHAPERS:
            raise ValueError(f"kind must be 'direct' or one of {sorted(SHAPERS)}, got {kind!r}")
        if not (bandwidth > 0 and np.isfinite(bandwidth)):
            raise ValueError(f"bandwidth must be positive, got {bandwidth!r}")
        if not (0 < accel_fraction <= 1):
            raise ValueError(f"accel_fraction must be in (0, 1], got {accel_fraction!r}")
        p = self.params
        self.name = self.kind = kind
        self.J_tot = total_inertia(p)
        self.bandwidth = float(bandwidth)
        self.kp = self.J_tot * self.bandwidth
        self.ki = self.kp * self.bandwidth / 4.0
        self.accel = accel_fraction * (p.M_max - p.M0) / self.J_tot
        self.modes = [] if kind == "direct" else pendulum_modes(p, self.kp, self.ki, self.dt)
        shaper = None if kind == "direct" else convolve(*(SHAPERS[kind](w, z) for w, z in self.modes))
        self.ramp = RampedSetPoint(self.accel, shaper)
        self.n_memory = 2 + self.ramp.n_memory  # set-point, PI integral, the ramp's

    def command(self, k, obs, x, memory):
        level = self.set_point(obs)
        t = k * self.dt
        R = self.ramp.update(t, level, self.changed(level, memory[:, 0]), memory[:, 2:])
        w0, w1 = self.ramp.value(t, R), self.ramp.value(t + self.dt, R)
        u, integ = pi_law(
            self.params, self.J_tot, self.kp, self.ki, self.dt, w0, (w1 - w0) / self.dt, x[:, 4], memory[:, 1]
        )
        return u, np.column_stack([level, integ, R])

    def describe(self):
        return {
            "name": self.name,
            "task": self.task.name,
            "modes": [(round(w, 4), round(z, 4)) for w, z in self.modes],
            "bandwidth": self.bandwidth,
            "accel": self.accel,
            "impulses": len(self.ramp.A),
            "shaper_span": round(self.ramp.span, 3),
        }


# --------------------------------------------------------------------------- LQR speed servo
class SetPointLQR(SetPointController):
    """Speed servo with sway feedback: ``M_cmd = M0 - K (z - z*(w_op), xi)`` (spec §10's ``lqr``).

    The cycles' LQR (:class:`~agents.baselines.lqr.LQRController`) regulates around a steady motion (the
    start-up's at ``omega*``); eq. 16 being linear, the same law regulates around steady slewing at the
    set-point ``z*(w_op)`` (:func:`steady_motions`), with the integral ``xi`` of the crane's speed error to
    it (the same anti-windup, :func:`~agents.baselines.lqr.lqr_law`), whatever the change's size and sign.

    Args:
        log_weights: the LQR weights (``None``: :data:`MANUAL_LOG_WEIGHTS`, the stop's).
        observer, process_noise: the Kalman filter in front of the gain (as ``lqr``'s).
    """

    name = "lqr"
    n_memory = 2  # set-point, xi

    def __init__(self, params=None, log_weights=None, observer=None, process_noise=None, **kwargs):
        super().__init__(params, **kwargs)
        self.observer = observer_for(self, observer, process_noise)
        self.log_weights = tuple(MANUAL_LOG_WEIGHTS if log_weights is None else log_weights)
        self.K = lqr_gain(self.params, self.target_speed, self.log_weights, self.dt)

    def command(self, k, obs, x, memory):
        p, level = self.params, self.set_point(obs)
        err = relative_state(x) - steady_motions(p, level)
        u, xi = lqr_law(self.K, err, memory[:, 1], p, self.dt, INTEGRATION_ZONE * self.target_speed)
        return u, np.column_stack([level, xi[:, 0]])

    def describe(self):
        out = {"name": self.name, "task": self.task.name, "log_weights": self.log_weights}
        return out if self.observer is None else {**out, "observer": self.observer.describe()}


# --------------------------------------------------------------------------- re-planning
class Replan(SetPointController):
    """At each change the LP from the current state to the steady state at the new set-point, tracked
    with LQR feedback (spec §10's ``replan``).

    The plan (:func:`crane_env.limit.replan`): the start-up's LP from the state ``x0`` seen at the change to
    steady slewing at ``w_op`` (``w_op > 0``), the stop's to rest (``w_op = 0``), with the drive's bounds
    only: from the steady state at the last set-point it is the segment's limit
    (:func:`crane_env.limit.segment_limit`), from a state still swinging it is the fastest way out. The
    feedback: ``M_cmd = u_ref - K (z - z_ref)``, then ``M0 - K (z - z*(w_op))`` after the plan
    (:func:`~agents.baselines.lqr.track_law`, as ``tracking``), ``K`` the LQR gain of :class:`SetPointLQR`
    (without its integral). On the design plant the feedback sees no error and the motion is the plan's. A
    plan is a deterministic function of the memory (the start state and the set-points), cached
    (:data:`DESIGN_CACHE`), so the controller stays stateless.

    Args:
        log_weights: the feedback's LQR weights (``None``: :data:`MANUAL_LOG_WEIGHTS`).
        observer, process_noise: the Kalman filter in front of the feedback (as ``tracking``'s).
    """

    name = "replan"
    n_memory = 12  # set-point, the one before, the change's step, the state then (9)

    def __init__(self, params=None, log_weights=None, observer=None, process_noise=None, **kwargs):
        super().__init__(params, **kwargs)
        self.observer = observer_for(self, observer, process_noise)
        self.log_weights = tuple(MANUAL_LOG_WEIGHTS if log_weights is None else log_weights)
        self.K = lqr_gain(self.params, self.target_speed, self.log_weights, self.dt)[:8]
        self._designs: OrderedDict[tuple, Reference | None] = OrderedDict()

    def design(self, x0: np.ndarray, level: float, before: float) -> Reference | None:
        """The plan from the task-frame state ``x0`` to steady slewing at ``level`` [rad/s] as a
        :class:`~agents.baselines.lqr.Reference` (``before``: the last set-point, for the plan's first
        guess of its length), or ``None`` if no plan of at most 60 s exists."""
        key = (np.asarray(x0, dtype=np.float64).tobytes(), float(level), float(before))
        if key in self._designs:
            self._designs.move_to_end(key)
            return self._designs[key]
        p, w, dt = self.params, self.target_speed, self.dt
        task, omega = ("start", level) if level > 0 else ("stop", w)
        try:
            guess = segment_limit(p, before / w, level / w, w, dt=dt)
            plan = replan(p, x0, omega, dt, task=task, guess=guess)
            ref = Reference.simulate(p, plan.commands, omega, dt, from_state(task, x0))
        except ValueError:
            ref = None  # (the regulator alone, below)
        self._designs[key] = ref
        if len(self._designs) > DESIGN_CACHE:
            self._designs.popitem(last=False)
        return ref

    def command(self, k, obs, x, memory):
        p, level = self.params, self.set_point(obs)
        mem = memory.copy()
        changed = self.changed(level, mem[:, 0])
        mem[changed, 1] = mem[changed, 0]
        mem[changed, 0], mem[changed, 2], mem[changed, 3:] = level[changed], k[changed], x[changed]
        u = np.empty(len(x))
        for i in range(len(x)):
            ref = self.design(mem[i, 3:], mem[i, 0], mem[i, 1])
            if ref is None:
                err = relative_state(x[i : i + 1]) - steady_motions(p, mem[i : i + 1, 0])
                u[i] = np.clip(p.M0 - err[0] @ self.K, -p.M_max, p.M_max)
            else:
                since = (k[i : i + 1] - mem[i : i + 1, 2]).astype(np.int64)
                u[i] = track_law(self.K, ref, since, x[i : i + 1], p, p.M_max, None)[0]
        return u, mem

    def describe(self):
        out = {"name": self.name, "task": self.task.name, "log_weights": self.log_weights}
        return out if self.observer is None else {**out, "observer": self.observer.describe()}
