"""The LP limit of a task (spec §4, §8): the fewest control periods of a zero-residual plan, by
bisection on the LP of :mod:`crane_env.limit.lp` (:func:`lp_steps`), the smoothest plan of that length
(:func:`lp_plan`), a plan from a given state (:func:`replan`) and an episode's limit in seconds
(:func:`episode_limit`). Every result is cached per plant, speed, task kind and target angle.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cache, lru_cache

import numpy as np

from ..params import CraneParams
from ..simulate import CONTROL_DT, N_SUBSTEPS
from ..tasks import Task, make_task
from .lp import MAX_PLAN_SECONDS, _by_reach, _reach_plan, _reach_steps, _solve, _terminal_system
from .plan import NO_LIMITS, LPPlan, PlanLimits


def _plan_key(p: CraneParams, omega, dt, n_sub, limits, task, theta) -> tuple:
    """The arguments a plan depends on, normalised (one cache entry whether ``omega`` is given or
    not; the task's kind and ``theta``, not its options)."""
    task = make_task(task)
    kind = type(task)()
    theta = float(theta) if task.target_position else 0.0
    omega = p.omega_star if omega is None else float(omega)
    return p, omega, dt, n_sub, NO_LIMITS if limits is None else limits, kind, theta


def lp_plan(
    p: CraneParams,
    omega: float | None = None,
    dt: float = CONTROL_DT,
    n_sub: int = N_SUBSTEPS,
    limits: PlanLimits = None,
    task: Task | str | None = None,
    theta: float = 0.0,
) -> LPPlan:
    """The time-optimal zero-residual plan of ``task`` (the start-up by default; ``theta``: the
    move's target angle [rad]) for parameters ``p`` (cached per parameter set), under ``limits``
    (:class:`PlanLimits`; ``None``: only the drive's ``|M_cmd| <= M_max``) and the task's speed limit.

    Raises:
        ValueError: if no plan of at most :data:`MAX_PLAN_SECONDS` exists.
    """
    return _lp_plan(*_plan_key(p, omega, dt, n_sub, limits, task, theta))


def lp_steps(
    p: CraneParams,
    omega: float | None = None,
    dt: float = CONTROL_DT,
    n_sub: int = N_SUBSTEPS,
    limits: PlanLimits = None,
    task: Task | str | None = None,
    theta: float = 0.0,
) -> int:
    """The length ``K`` [control periods] of :func:`lp_plan`'s plan, by the bisection alone (cached;
    without the LP that picks the smoothest plan of that length): the LP limit is ``K dt``.

    Raises:
        ValueError: if no plan of at most :data:`MAX_PLAN_SECONDS` exists.
    """
    return _lp_steps(*_plan_key(p, omega, dt, n_sub, limits, task, theta))


@lru_cache(maxsize=256)
def _lp_steps(
    p: CraneParams, omega: float, dt: float, n_sub: int, limits: PlanLimits, task: Task, theta: float
) -> int:
    if _by_reach(limits, task):
        return _reach_steps(p, omega, dt, n_sub, limits, task, theta)
    feasible = lambda K: _solve(p, omega, K, dt, n_sub, False, limits, task, theta).status == 0  # noqa: E731
    # where to start: the rigid body cannot be faster than the command bound and M0 allow (the
    # start-up, the stop); for the move it is only a guess, checked below: under the speed limit
    # on beta' the swinging load may run ahead of the crane
    lo = max(1, int(task.min_time(p, omega, theta, limits.command * p.M_max) / dt) - 1)
    if limits.duration is not None:  # a given length: feasible or not
        K = max(1, math.ceil(limits.duration / dt - 1e-9))
        if not feasible(K):
            raise ValueError(
                f"no zero-residual plan of {limits.duration} s under {limits} for these parameters"
            )
        return K
    # grow the gap above the rigid bound geometrically (a long move's bound is close: doubling K
    # itself would solve LPs of twice the plan's size), then bisect
    step = max(1, lo // 16)
    bound, hi = lo, lo + step  # (bound: the one lo not solved for)
    while not feasible(hi):
        lo, hi, step = hi, hi + 2 * step, 2 * step
        if hi * dt > MAX_PLAN_SECONDS:
            raise ValueError(f"no zero-residual plan within {MAX_PLAN_SECONDS} s for these parameters")
    while True:
        while hi - lo > 1:  # invariant: lo infeasible (or the bound), hi feasible
            mid = (lo + hi) // 2
            if feasible(mid):
                hi = mid
            else:
                lo = mid
        if lo != bound or lo < 1 or not feasible(lo):
            return hi
        hi = lo  # the bound was feasible: search below it (from a new bound, to be checked alike)
        lo = bound = max(0, lo - max(1, lo // 16))


@lru_cache(maxsize=128)
def _lp_plan(
    p: CraneParams, omega: float, dt: float, n_sub: int, limits: PlanLimits, task: Task, theta: float
) -> LPPlan:
    if _by_reach(limits, task):
        return _reach_plan(p, omega, dt, n_sub, limits, task, theta)
    hi = _lp_steps(p, omega, dt, n_sub, limits, task, theta)
    res = _solve(p, omega, hi, dt, n_sub, True, limits, task, theta)
    if res.status != 0:  # the smoothing LP should never fail where the feasibility LP did not
        res = _solve(p, omega, hi, dt, n_sub, False, limits, task, theta)
    u = np.clip(res.x, *limits.command_bounds()) * p.M_max
    A, b = _terminal_system(p, omega, hi, dt, n_sub, task, theta)
    return LPPlan(
        commands=u, seconds=hi * dt, steps=hi, terminal_error=float(np.abs(A @ (u / p.M_max) - b).max())
    )


@cache
def _from_state_class(cls: type) -> type:
    """``cls`` (a task class) with its start replaced by a given state ``x0`` (one subclass per task
    class)."""

    @dataclass(frozen=True)
    class FromState(cls):  # type: ignore[valid-type, misc]
        x0: tuple = ()
        guess: float = 0.0

        def initial_state(self, p: CraneParams, w: float, theta: float = 0.0) -> np.ndarray:
            return np.array(self.x0, dtype=np.float64)

        def min_time(self, p: CraneParams, w: float, theta: float, torque: float) -> float:
            # no rigid bound from an arbitrary state: where the bisection starts, checked there
            # (from one period without a guess)
            return self.guess

    FromState.__name__ = FromState.__qualname__ = f"{cls.__name__}FromState"
    return FromState


def from_state(task: Task | str | None, x0: np.ndarray, guess: float = 0.0) -> Task:
    """``task`` started from the task-frame plant state ``x0`` ``(9,)`` instead of its own start: the
    task a re-plan solves (:func:`replan`), and its :class:`~agents.baselines.lqr.Reference`'s start.
    ``guess`` [s]: where the plan's bisection starts (its length is searched above and below it)."""
    task = make_task(task)
    x0 = np.asarray(x0, dtype=np.float64).reshape(-1)
    if x0.shape != (9,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be a finite plant state of shape (9,), got shape {x0.shape}")
    if not (np.isfinite(guess) and guess >= 0.0):
        raise ValueError(f"guess must be a time >= 0 [s], got {guess!r}")
    fields = {f.name: getattr(task, f.name) for f in dataclasses.fields(task)}
    return _from_state_class(type(task))(**fields, x0=tuple(float(v) for v in x0), guess=float(guess))


def replan(
    p: CraneParams,
    x0: np.ndarray,
    omega: float | None = None,
    dt: float = CONTROL_DT,
    n_sub: int = N_SUBSTEPS,
    limits: PlanLimits = None,
    task: Task | str | None = None,
    theta: float = 0.0,
    guess: float = 0.0,
) -> LPPlan:
    """The time-optimal zero-residual plan of ``task`` on ``p`` from the plant state ``x0`` (task
    frame) instead of the task's start: the same LP and bisection (:func:`lp_plan`), the terminal
    state the task's; ``guess`` [s] a length to start the bisection from (the same plan, fewer LPs
    when close). A plan of a re-identified plant from where the crane is now
    (:mod:`~agents.baselines.adaptive`).

    Raises:
        ValueError: for a bad ``x0`` or ``guess``, or if no plan of at most :data:`MAX_PLAN_SECONDS` exists.
    """
    task = make_task(task)
    if _by_reach(PlanLimits.coerce(limits), task):
        raise ValueError("replan: free_ends plans start at rest; give a move from a state no free_ends")
    omega = p.omega_star if omega is None else float(omega)
    return _lp_plan(p, omega, dt, n_sub, PlanLimits.coerce(limits), from_state(task, x0, guess), float(theta))


def lp_limit(
    p: CraneParams,
    omega: float | None = None,
    dt: float = CONTROL_DT,
    task: Task | str | None = None,
    theta: float = 0.0,
) -> tuple[float, np.ndarray]:
    """The LP limit of ``task`` (the start-up by default): the shortest zero-residual plan [s] and
    its commands ``(K,)`` [N m] (cached)."""
    plan = lp_plan(p, omega, dt, task=task, theta=theta)
    return plan.seconds, plan.commands.copy()


def episode_limit(
    params: CraneParams,
    task: Task | str | None = None,
    target_speed: float | None = None,
    theta: float = 0.0,
    *,
    dt: float = CONTROL_DT,
    n_sub: int = N_SUBSTEPS,
) -> float:
    """The LP limit [s] of one episode (spec §4, §8): the length of the shortest zero-residual plan
    of ``task`` (its kind; the start-up by default) on the plant ``params`` at ``target_speed``
    [rad/s] (``None``: ``params.omega_star``) to the target angle ``theta`` [rad] (the move's; ignored
    by the tasks without one), with the env's control period ``dt`` and RK4 substeps ``n_sub``:
    :func:`lp_steps` ``* dt``, its cache shared (256 entries: a plan of :func:`lp_plan` for the same
    arguments reuses the length).

    What it costs: a cached call 3 us (start-up, stop) to 7 us (move); a first call for a plant,
    speed and angle the plant's map and the bisection's feasibility LPs, in one process per case on
    a 2-core machine shared with other jobs (``docs/tasks.md``): start-up and stop 0.02 s on the
    nominal plant, 0.02-0.04 s on plants drawn from ``SlewCraneRandom-v0``'s spread; the move on the
    nominal plant 0.09 s at 15, 0.32 s at 45, 1.0-1.5 s at 90, 3.2 s at 135 and 6.5-7.5 s at 180
    degrees (a drawn plant: 0.2-0.5 s at 45, 0.8-1.1 s at 90, 6.6 s at 180 degrees; up to 2-3x that
    under load). A drawn plant or a drawn target is a new entry: every episode pays the first call.
    The first ``import crane_env.limit`` loads SciPy's ``optimize`` (0.3 s).

    Raises:
        ValueError: if no plan of at most :data:`~crane_env.limit.lp.MAX_PLAN_SECONDS` exists, or for a
            task whose episode is a run of segments (manual mode: :func:`segment_limit`).
    """
    task = make_task(task)
    if task.segmented:
        raise ValueError(f"the {task.name} task's limit is per segment: segment_limit")
    return lp_steps(params, target_speed, dt, n_sub, task=task, theta=theta) * dt


def segment_limit(
    params: CraneParams,
    level_from: float,
    level_to: float,
    target_speed: float | None = None,
    *,
    dt: float = CONTROL_DT,
    n_sub: int = N_SUBSTEPS,
) -> float:
    """The LP limit [s] of one segment of manual mode (spec §10): the shortest zero-residual plan from
    the steady state at ``level_from`` to the steady state at ``level_to`` (levels in units of
    ``target_speed``, ``omega*`` by default). Steady slewing at any speed holds ``M0`` with the same
    command bounds, and eq. 16 is linear: in the deviation from the new steady state the plan is the
    start-up's to ``(level_to - level_from) w`` on the way up, the stop's from ``(level_from - level_to)
    w`` on the way down (:func:`episode_limit`, cached alike); 0 for equal levels."""
    w = params.omega_star if target_speed is None else float(target_speed)
    step = float(level_to) - float(level_from)
    if step == 0.0:
        return 0.0
    return episode_limit(params, "start" if step > 0 else "stop", abs(step) * w, dt=dt, n_sub=n_sub)
