"""A smooth profile: the ``ramp`` baseline (the paper's recommendation instead of the direct start).

An open-loop torque S-curve: the excess torque over the resisting torque ``M0`` rises along a
raised cosine, holds, and falls back along a raised cosine (a trapezoid with smooth edges),
then the drive holds ``M0``. Its area is the rigid-body momentum the task changes,
``J_tot (w_end - w_start)`` (the total angular momentum obeys ``dH/dt = M - M0``, eq. 16), so the
crane ends at the task's final speed on average whatever the shape:

* start-up: ``+J_tot omega*``, the excess at most ``M_max - M0``;
* stop: ``-J_tot omega*`` (a braking S-curve), the excess at least ``-(M_max + M0)`` (``M0`` helps).

Duration ``T`` and edge fraction ``f`` are tuned by a scan on the design plant for the best
``time_to_usable`` of the task (:func:`tune_ramp`): the sway left behind depends on how much of
the profile's spectrum falls on the two pendulum modes.

* move (by ``theta``): an accelerating S-curve, a cruise at ``M0`` and a braking S-curve with the
  same duration and edge (:func:`move_commands`). The braking curve starts at a fractional time,
  period-averaged like every edge, timed so that the rigid crane travels exactly ``theta``; a move
  too short for a cruise at ``omega*`` keeps both curves' shapes at a lower peak speed. ``T`` and
  ``f`` are tuned per angle by the same scan on the move's yardsticks (a design above the speed
  limit at a control step counts as not usable; 1-3 s per angle, cached), not reused from the
  start and the stop: reusing those (8.25 s, 0.3 each; the stop's scan finds the start's mirror
  image) leaves the two curves' residual sways adding with a phase set by the cruise -- at 180
  degrees not usable (4.9 cm payload residual), at 30 degrees a 15.7 s move at 0.67 ``omega*``,
  against 10.85 s tuned (measured on the nominal plant through the env).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from crane_env import CONTROL_DT, CraneParams
from crane_env.tasks import Task, make_task

from ..base import ScheduleController
from .linear import total_inertia
from .tuning import batch_closed_loop, score

#: The scan: durations [s] (from the shortest the torque limit allows) and edge fractions.
DURATION_STEP = 0.05
MAX_DURATION = 15.0
EDGE_FRACTIONS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5)
#: The move's rigid travel is met to this [rad] by Newton steps on the braking start.
TRAVEL_TOL = 1e-12
MAX_NEWTON = 20
#: Samples per control period of the period averages.
_FINE = 20


def _check_edge(duration: float, edge: float, dt: float) -> None:
    if not (0.0 < edge <= 0.5):
        raise ValueError(f"ramp edge fraction must be in (0, 0.5], got {edge!r}")
    if not duration >= dt - 1e-9:
        raise ValueError(f"ramp duration must be at least one control period, got {duration!r}")


def s_curve_shape(
    duration: float, edge: float, steps: int, dt: float = CONTROL_DT, start: float = 0.0
) -> np.ndarray:
    """The S-curve's unit shape ``s(t - start)`` averaged over each of ``steps`` control periods ``(steps,)``:
    ``s`` rises over ``edge * duration`` as ``(1 - cos)/2``, holds at 1 and falls symmetrically
    (zero outside ``[0, duration]``; ``start`` may be a fraction of a period)."""
    _check_edge(duration, edge, dt)
    t = (np.arange(steps * _FINE) + 0.5) * (dt / _FINE) - start
    s = np.clip(np.minimum(t, duration - t) / (edge * duration), 0.0, 1.0)
    return (0.5 * (1.0 - np.cos(np.pi * s))).reshape(steps, _FINE).mean(axis=1)


def _torque_room(p: CraneParams, speed_change: float) -> float:
    """The largest excess torque the drive has for a speed change of this sign (``M0`` resists
    accelerating and helps braking)."""
    return p.M_max - p.M0 if speed_change > 0 else p.M_max + p.M0


def scaled_excess(
    p: CraneParams, shape: np.ndarray, speed_change: float, dt: float = CONTROL_DT
) -> np.ndarray:
    """The excess torque ``shape * A`` [N m] whose sum over the periods is exactly
    ``J_tot speed_change / dt``.

    Raises:
        ValueError: if the profile would need more torque than the drive has.
    """
    excess = shape * (total_inertia(p) * speed_change / dt / shape.sum())
    if np.abs(excess).max() > _torque_room(p, speed_change) + 1e-6:
        raise ValueError(
            f"ramp duration {shape.size * dt:g} s is too short for the torque limit M_max={p.M_max}"
        )
    return excess


def s_curve_commands(
    p: CraneParams,
    duration: float,
    edge: float,
    omega: float | None = None,
    dt: float = CONTROL_DT,
    speed_change: float | None = None,
) -> np.ndarray:
    """Torque commands ``(K,)`` [N m] per control period of one S-curve: ``M0`` plus the excess
    :func:`scaled_excess` of :func:`s_curve_shape`.

    Args:
        omega: the reference speed (``p.omega_star`` by default).
        speed_change: the rigid crane's speed change [rad/s]: ``+omega`` (the start-up, default),
            ``-omega`` (the stop).

    Raises:
        ValueError: if the profile would need more than ``M_max`` (``duration`` too short).
    """
    omega = p.omega_star if omega is None else float(omega)
    speed_change = omega if speed_change is None else float(speed_change)
    K = math.ceil(duration / dt - 1e-9)
    return p.M0 + scaled_excess(p, s_curve_shape(duration, edge, max(K, 1), dt), speed_change, dt)


def shortest_duration(
    p: CraneParams, edge: float, omega: float | None = None, speed_change: float | None = None
) -> float:
    """The shortest S-curve the torque limit allows: area ``A (1 - f) T = J_tot |speed change|``,
    ``A`` at most :func:`_torque_room`."""
    omega = p.omega_star if omega is None else float(omega)
    speed_change = omega if speed_change is None else float(speed_change)
    return total_inertia(p) * abs(speed_change) / (_torque_room(p, speed_change) * (1.0 - edge))


def speed_change(task: Task, p: CraneParams, omega: float) -> float:
    """The speed change [rad/s] a task's S-curve makes: from its start's speed to its final speed."""
    return task.final_speed * omega - float(task.initial_state(p, omega)[5])


#: A tuned move must keep ``beta' <= (1 + this) omega*`` at the control steps (the move's limit with
#: a margin for the substeps between, within the 2 % the task allows).
SPEED_MARGIN = 0.01


def ramp_commands(
    p: CraneParams, duration: float, edge: float, omega: float, dt: float, task: Task, theta: float = 0.0
) -> np.ndarray:
    """The ramp's commands for ``task``: one S-curve (start, stop: :func:`s_curve_commands`), or the
    move's S-curve, cruise and braking S-curve with the same ``(duration, edge)`` (:func:`move_commands`)."""
    if task.target_position:
        return move_commands(p, omega, theta, (duration, edge), (duration, edge), dt)[0]
    return s_curve_commands(p, duration, edge, omega, dt, speed_change(task, p, omega))


@lru_cache(maxsize=64)
def tune_ramp(
    p: CraneParams,
    omega: float | None = None,
    dt: float = CONTROL_DT,
    task: str = "start",
    theta: float = 0.0,
) -> tuple[float, float, float]:
    """Scan duration and edge fraction on the design plant ``p`` for the best ``time_to_usable`` of
    ``task`` (``"start"``, ``"stop"``, or ``"move"`` by ``theta`` [rad]: both S-curves alike, a design
    that exceeds the speed limit by more than :data:`SPEED_MARGIN` at a control step counting as not
    usable); returns ``(duration, edge, time_to_usable)``."""
    omega = p.omega_star if omega is None else float(omega)
    kind = make_task(task)
    change = omega if kind.target_position else speed_change(kind, p, omega)
    designs = []
    for f in EDGE_FRACTIONS:
        t0 = math.ceil(shortest_duration(p, f, omega, change) / DURATION_STEP + 1e-6) * DURATION_STEP
        designs += [(T, f) for T in np.arange(t0, MAX_DURATION + 1e-9, DURATION_STEP)]
    best = (math.inf, 0.0, 0.0)
    for chunk in range(0, len(designs), 400):
        part = designs[chunk : chunk + 400]
        cmds = [ramp_commands(p, T, f, omega, dt, kind, theta) for T, f in part]
        U = np.full((len(part), max(c.size for c in cmds) + 1), p.M0)
        for i, c in enumerate(cmds):
            U[i, : c.size] = c

        def law(k, x, mem, U=U):
            return U[:, min(k, U.shape[1] - 1)], mem

        m = batch_closed_loop(p, law, len(part), dt=dt, omega=omega, task=kind, theta=theta)
        s = score(m, horizon=math.inf)
        if kind.speed_limit is not None:
            s = np.where(m["peak_speed"] <= kind.speed_limit * omega * (1.0 + SPEED_MARGIN), s, np.inf)
        i = int(np.argmin(s))
        if s[i] < best[0]:
            best = (float(s[i]), float(part[i][0]), float(part[i][1]))
    if not math.isfinite(best[0]):
        raise ValueError(f"no ramp of the scan is usable for the task {task!r} (theta={theta!r} rad)")
    return round(best[1], 6), best[2], best[0]


def _rigid_travel(excess: np.ndarray, J: float, dt: float) -> float:
    """How far a rigid crane starting at rest turns under excess torques ``(K,)`` of zero sum, one per
    period, when it ends at rest: ``-(dt^2/J) sum_k e_k (k + 1/2)`` [rad] (``beta(T) = -(1/J) int t e dt``;
    the drive's lag delays the torque but keeps both its sum and this moment when the sum is zero)."""
    k = np.arange(excess.size) + 0.5
    return float(-(dt**2 / J) * np.dot(excess, k))


def move_commands(
    p: CraneParams,
    omega: float,
    theta: float,
    up: tuple[float, float],
    down: tuple[float, float],
    dt: float = CONTROL_DT,
) -> tuple[np.ndarray, float, float]:
    """The ramp move's commands ``(K,)`` [N m]: the S-curve ``up = (duration, edge)`` to the peak speed,
    a cruise at ``M0``, the braking S-curve ``down`` started at a fractional time so that the rigid
    crane turns exactly ``theta`` [rad] and ends at rest.

    The peak speed is ``omega``, or lower when ``theta`` is too short for a cruise (the curves
    back to back, at the speed that covers ``theta``).

    Returns:
        the commands, the braking curve's start [s] and the peak speed [rad/s].
    """
    if not (math.isfinite(theta) and theta > 0):
        raise ValueError(f"the move's target angle theta must be positive and finite, got {theta!r}")
    J = total_inertia(p)
    Ta, Tb = up[0], down[0]
    steps = math.ceil((Ta + Tb + theta / omega) / dt) + 2
    rise = s_curve_shape(*up, steps, dt)

    def commands(start: float, v: float) -> np.ndarray:
        fall = s_curve_shape(*down, steps, dt, start)
        return scaled_excess(p, rise, v, dt) + scaled_excess(p, fall, -v, dt)

    back_to_back = _rigid_travel(commands(Ta, omega), J, dt)  # (linear in the peak speed)
    if back_to_back >= theta:
        start, v = Ta, omega * theta / back_to_back
    else:
        start, v = Ta + (theta - back_to_back) / omega, omega
        # d travel / d start = omega (exactly for a rigid crane in continuous time)
        for _ in range(MAX_NEWTON):
            miss = theta - _rigid_travel(commands(start, omega), J, dt)
            if abs(miss) <= TRAVEL_TOL:
                break
            start += miss / omega
        else:
            # (not seen)
            raise ValueError(f"the ramp move's braking start did not converge for theta={theta!r}")
    excess = commands(start, v)
    last = int(np.flatnonzero(np.abs(excess) > 0)[-1]) + 1
    return p.M0 + excess[:last], float(start), float(v)


class Ramp(ScheduleController):
    """The tuned torque S-curve(s) of the task (open loop), then ``M0``.

    * start, stop: one S-curve;
    * move: the S-curve up, a cruise, the braking S-curve with the same duration and edge
      (:func:`move_commands`).

    Args:
        duration: S-curve duration [s]; with ``edge``, tuned by :func:`tune_ramp` for the task
            (and the move's ``theta``) when ``None``.
        edge: fraction of the duration spent on each raised-cosine edge.
    """

    name = "ramp"
    tasks = ("start", "stop", "move")

    def __init__(
        self,
        params: CraneParams | None = None,
        duration: float | None = None,
        edge: float | None = None,
        **kwargs,
    ):
        from crane_env import DEFAULT_PARAMS

        p = DEFAULT_PARAMS if params is None else params
        task = make_task(kwargs.get("task"))
        omega = kwargs.get("target_speed") or p.omega_star
        dt = kwargs.get("dt", CONTROL_DT)
        theta = float(kwargs.get("theta", 0.0)) if task.target_position else 0.0
        if duration is None or edge is None:
            T, f, _ = tune_ramp(p, omega, dt, task.name, theta)
            duration = T if duration is None else duration
            edge = f if edge is None else edge
        self.ramp_duration, self.edge = float(duration), float(edge)
        super().__init__(ramp_commands(p, self.ramp_duration, self.edge, omega, dt, task, theta), p, **kwargs)

    def describe(self):
        return {
            "name": self.name,
            "task": self.task.name,
            "duration": self.ramp_duration,
            "edge": self.edge,
            "target_speed": self.target_speed,
        }


#: The start-up's name of :class:`Ramp` (kept for existing callers).
RampStart = Ramp
