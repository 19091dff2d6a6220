"""The LP of a zero-residual plan of ``K`` control periods (spec §4, §8) and the move's table of the
farthest target per plan length: what :mod:`crane_env.limit.search` bisects on.

The state after ``K`` periods is affine in the commands (:func:`_responses`, :func:`_terminal_system`),
so the task's terminal state is a set of linear equalities and every :class:`PlanLimits` limit a set of
linear inequalities (:func:`_limit_rows`) of the commands ``u`` (in units of ``M_max``, ``|u| <= 1``):
:func:`_system` assembles them, :func:`_solve` asks HiGHS (``scipy.optimize.linprog``) for a feasible
plan or the smoothest one (least total variation, :func:`_tv_linprog`).
"""

from __future__ import annotations

import dataclasses
import math
from functools import lru_cache

import numpy as np
from scipy.optimize import linprog

from .. import metrics
from ..params import CraneParams
from ..tasks import START, Task
from .linear import (
    _T,
    Z_ALPHA_D,
    Z_BETA_D,
    Z_GRIP,
    Z_PAY,
    Z_TWIST,
    relative_model,
    relative_state,
    steady_motion,
    tolerance_scale,
)
from .plan import NO_LIMITS, STIFFNESS_POINTS, LPPlan, PlanLimits

#: Longest plan searched [s].
MAX_PLAN_SECONDS = 90.0


def _responses(
    p: CraneParams, omega: float, K: int, dt: float, n_sub: int, task: Task = START, theta: float = 0.0
):
    """The relative states ``z_k = Z[k] u + c[k]``, ``k = 0..K``, from the task's start, for commands
    ``u`` in units of ``M_max``: ``Z`` ``(K+1, 8, K)``, ``c`` ``(K+1, 8)``."""
    m = relative_model(p, omega, dt, n_sub)
    Z = np.zeros((K + 1, 8, K))
    c = np.empty((K + 1, 8))
    c[0] = relative_state(task.initial_state(p, omega, theta))
    g = m.g * p.M_max
    for k in range(1, K + 1):
        Z[k] = m.F @ Z[k - 1]
        Z[k][:, k - 1] += g
        c[k] = m.F @ c[k - 1] + m.h
    return Z, c


def _limit_rows(
    p: CraneParams,
    omega: float,
    K: int,
    dt: float,
    n_sub: int,
    limits: PlanLimits,
    task: Task = START,
    theta: float = 0.0,
):
    """``(A_ub, b_ub)`` of the state limits at steps ``1..K`` (empty without limits), rows scaled to 1;
    with the task's speed limit (the move's ``beta' <= omega``)."""
    rows = []
    if limits.offset is not None:  # d_p = rho ((beta-phi) + (phi-psi)), spec §1
        w = np.zeros(8)
        w[Z_GRIP] = w[Z_PAY] = p.rho
        rows.append((w, limits.offset))
    if limits.elastic is not None:  # Mc = c (alpha-beta) + b2 (alpha'-beta'), spec §1
        w = np.zeros(8)
        w[Z_TWIST], w[Z_ALPHA_D], w[Z_BETA_D] = p.c, p.b2, -p.b2
        rows.append((w, limits.elastic))
    floors = []  # (first step, last step, speed floor): beta'_k >= floor for first <= k <= last
    step = lambda t: min(K, max(1, math.ceil(t / dt - 1e-9)))  # noqa: E731  (after K: the steady motion)
    if limits.reach is not None:
        floors.append((step(limits.reach), K, metrics.T95_FRACTION * omega))
    if limits.touch is not None:
        # a hair above 95 %, so that the LP's tolerance cannot leave the simulated speed just short
        floors.append((step(limits.touch), step(limits.touch), (1.0 + 1e-6) * metrics.T95_FRACTION * omega))
        if limits.floor is not None:
            floors.append((step(limits.touch), K, limits.floor * omega))
    ceiling = task.speed_limit
    on_states = bool(rows or floors) or ceiling is not None  # (rows on the states along the plan)
    if not on_states and limits.stiffness is None:
        return np.zeros((0, K)), np.zeros(0)
    A, b = [], []
    if limits.stiffness is not None:  # |z_K - z*| <= band (tolerance units) on every c (1 + f s)
        for f in STIFFNESS_POINTS:
            q = dataclasses.replace(p, c=p.c * (1.0 + f * limits.stiffness))
            Ae, be = _terminal_system(q, omega, K, dt, n_sub, task, theta)
            A += [Ae, -Ae]
            b += [be + limits.stiffness_band, limits.stiffness_band - be]
        if not on_states:
            return np.concatenate(A), np.concatenate(b)
    Z, c = _responses(p, omega, K, dt, n_sub, task, theta)
    if ceiling is not None:  # beta'_k / (limit omega) <= 1
        top = ceiling * omega
        A.append(Z[1:, Z_BETA_D] / top)
        b.append(1.0 - c[1:, Z_BETA_D] / top)
    for w, bound in rows:
        a, v = (w @ Z[1:]) / bound, (c[1:] @ w) / bound  # (K, K), (K,)
        A += [a, -a]
        b += [1.0 - v, 1.0 + v]
    for first, last, floor in floors:  # -beta'_k / floor <= -1
        A.append(-Z[first : last + 1, Z_BETA_D] / floor)
        b.append(-1.0 + c[first : last + 1, Z_BETA_D] / floor)
    return np.concatenate(A), np.concatenate(b)


def _terminal_system(
    p: CraneParams, omega: float, K: int, dt: float, n_sub: int, task: Task = START, theta: float = 0.0
):
    """``(A_eq, b_eq)`` of the task's terminal state in tolerance units, for commands in units of
    ``M_max``: ``z_K = z*`` (the steady motion at the task's final speed) and, for a task with a
    target angle, ``beta_K = 0`` in the task frame (spec §8)."""
    m = relative_model(p, omega, dt, n_sub)
    W = np.zeros((9, 9))  # the (beta, z) map: beta+ = beta + beta_row z + beta_g u + beta_h
    W[0, 0], W[0, 1:], W[1:, 1:] = 1.0, m.beta_row, m.F
    g, h = np.r_[m.beta_g, m.g], np.r_[m.beta_h, m.h]
    z = _T @ task.initial_state(p, omega, theta)
    cols = np.empty((9, K))
    Fj = np.eye(9)
    for j in range(K):  # column K-1-j is W^j g; the free response accumulates alongside
        cols[:, K - 1 - j] = Fj @ g
        Fj = W @ Fj
    for _ in range(K):
        z = W @ z + h
    rows = slice(0 if task.target_position else 1, 9)  # beta only where the task has a target angle
    scale = np.r_[metrics.OFFSET_TOL / p.rho, tolerance_scale(p, omega)]
    target = np.r_[0.0, steady_motion(p, task.final_speed * omega)]
    A = cols[rows] * p.M_max / scale[rows, None]
    b = (target[rows] - z[rows]) / scale[rows]
    return A, b


def _solve(
    p: CraneParams,
    omega: float,
    K: int,
    dt: float,
    n_sub: int,
    smooth: bool,
    limits: PlanLimits = None,
    task: Task = START,
    theta: float = 0.0,
):
    limits = NO_LIMITS if limits is None else limits
    A, b, L, l, D, d, held = _system(p, omega, K, dt, n_sub, limits, task, theta)
    if smooth:  # the least total variation
        res = _tv_linprog(np.zeros(A.shape[1]), 1.0, A, b, L, l, D, d, limits.command_bounds())
    else:
        ub = {"A_ub": L, "b_ub": l} if len(l) else {}
        bounds = [limits.command_bounds()] * A.shape[1]
        res = linprog(np.zeros(A.shape[1]), A_eq=A, b_eq=b, bounds=bounds, method="highs", **ub)
    if res.status == 0:
        res.x = _with_held(res.x[: A.shape[1]], held, p)
    return res


def _tv_linprog(cost, weight: float, A, b, L, l, D, d, bounds: tuple[float, float]):
    """``linprog`` of ``min cost u + weight sum_k s_k``, ``s_k >= |(D u - d)_k|`` (the commands' total
    variation), ``A u = b``, ``L u <= l``, ``low <= u <= high`` (``bounds``): its ``x`` is ``(u, s)``."""
    n, m = A.shape[1], D.shape[0]
    I = np.eye(m)
    return linprog(
        np.r_[cost, np.full(m, weight)],
        A_ub=np.block([[D, -I], [-D, -I], [L, np.zeros((len(l), m))]]),
        b_ub=np.r_[d, -d, l],
        A_eq=np.c_[A, np.zeros((A.shape[0], m))],
        b_eq=b,
        bounds=[bounds] * n + [(0.0, None)] * m,
        method="highs",
    )


def _with_held(x: np.ndarray, held: np.ndarray, p: CraneParams) -> np.ndarray:
    """The ``(K,)`` commands [units of M_max] of the free ones ``x``, ``M0`` where ``held``."""
    u = np.full(held.shape, p.M0 / p.M_max)
    u[~held] = x
    return u


def _system(
    p: CraneParams,
    omega: float,
    K: int,
    dt: float,
    n_sub: int,
    limits: PlanLimits | None,
    task: Task,
    theta: float,
):
    """The LP of a plan of ``K`` periods in its free commands (units of ``M_max``): the terminal
    equalities ``A u = b``, the limits ``L u <= l``, the total variation's differences ``D u - d``
    (``u_(-1) = u_K = M0/M_max``) and the mask ``held`` ``(K,)`` of the commands held at ``M0``
    (:attr:`PlanLimits.free_ends`), whose share is on the right-hand sides."""
    limits = NO_LIMITS if limits is None else limits
    A, b = _terminal_system(p, omega, K, dt, n_sub, task, theta)
    L, l = _limit_rows(p, omega, K, dt, n_sub, limits, task, theta)
    hold = p.M0 / p.M_max
    D = np.zeros((K + 1, K))
    D[np.arange(K), np.arange(K)] = 1.0
    D[np.arange(1, K + 1), np.arange(K)] = -1.0
    d = np.zeros(K + 1)
    d[0], d[-1] = hold, -hold  # D u - d = (u_k - u_(k-1))_k
    held = np.zeros(K, dtype=bool)
    if limits.free_ends is not None:
        ends = math.ceil(limits.free_ends / dt - 1e-9)
        held[ends : K - ends] = True
    if held.any():  # the held commands move to the right-hand sides
        b, l, d = b - A[:, held].sum(1) * hold, l - L[:, held].sum(1) * hold, d - D[:, held].sum(1) * hold
        A, L, D = A[:, ~held], L[:, ~held], D[:, ~held]
        D, d = D[D.any(1)], d[D.any(1)]  # (a step between two held commands varies by nothing)
    return A, b, L, l, D, d, held


#: What a unit of the commands' total variation (in ``M_max``) costs a farthest plan, in band
#: tolerances (5 cm) of reach: without it the LP's vertices chatter between the limits where nothing
#: binds. At 90 degrees on the nominal plant (free_ends 12 s) the total variation is 58 without, 18
#: with 0.05 (the plain LP's smoothest plan: 13); the plan lengths at 30, 45, 60, 90, 120 and 180
#: degrees stay, 75 degrees takes one period more.
REACH_SMOOTHING = 0.05


def _by_reach(limits: PlanLimits, task: Task) -> bool:
    """Whether a plan of ``task`` under ``limits`` comes from :func:`_farthest`'s table (a task with
    a target angle, :attr:`PlanLimits.free_ends`, no limit that depends on the target)."""
    return (
        task.target_position
        and limits.free_ends is not None
        and limits.stiffness is None
        and limits.duration is None
    )


@lru_cache(maxsize=4096)
def _farthest(p: CraneParams, omega: float, dt: float, n_sub: int, limits: PlanLimits, task: Task, K: int):
    """The farthest target a plan of ``K`` periods reaches at rest under ``limits`` and the task's
    speed limit: ``(theta_max [rad], commands (K,) [units of M_max])``, ``(-inf, None)`` if none.

    The terminal state is affine in the commands and the target together, and the limits do not
    depend on the target, so the plans of ``K`` periods and their targets form a convex set: every
    target between those of two plans of ``K`` periods is reached by their mixture, in ``K``
    periods, within every limit (:func:`_reach_plan`)."""
    A, b, L, l, D, d, held = _system(p, omega, K, dt, n_sub, limits, task, 0.0)
    # in the task frame of theta = 0 the end angle is beta_K = (A[0] u - b[0]) OFFSET_TOL / rho:
    # maximise it (free in the LP: A's other rows only), less REACH_SMOOTHING per unit of total variation
    bounds = limits.command_bounds()
    res = _tv_linprog(-A[0], REACH_SMOOTHING, A[1:], b[1:], L, l, D, d, bounds)
    if res.status != 0:
        return -math.inf, None
    x = np.clip(res.x[: A.shape[1]], *bounds)
    return float((A[0] @ x - b[0]) * metrics.OFFSET_TOL / p.rho), _with_held(x, held, p)


def _reach_steps(
    p: CraneParams, omega: float, dt: float, n_sub: int, limits: PlanLimits, task: Task, theta: float
) -> int:
    """The fewest periods whose farthest plan (:func:`_farthest`) reaches ``theta``: from the rigid
    crane's time, grown geometrically and bisected, then stepped down while a shorter one reaches
    (the farthest targets are cached per length: a new target mostly costs no LP)."""
    reach = lambda K: _farthest(p, omega, dt, n_sub, limits, task, K)[0] >= theta - 1e-12  # noqa: E731
    lo = max(1, int(task.min_time(p, omega, theta, limits.command * p.M_max) / dt))
    step, hi = 1, lo
    while not reach(hi):
        lo, hi, step = hi, hi + step, 2 * step
        if hi * dt > MAX_PLAN_SECONDS:
            raise ValueError(f"no zero-residual plan within {MAX_PLAN_SECONDS} s for these parameters")
    while hi - lo > 1:  # lo does not reach (or is the guess), hi does
        mid = (lo + hi) // 2
        lo, hi = (lo, mid) if reach(mid) else (mid, hi)
    # (the swinging load may run ahead of the crane: the rigid time is a guess)
    while hi > 1 and reach(hi - 1):
        hi -= 1
    return hi


def _reach_plan(
    p: CraneParams, omega: float, dt: float, n_sub: int, limits: PlanLimits, task: Task, theta: float
) -> LPPlan:
    """The plan to ``theta`` of :func:`_reach_steps` periods: the mixture of that length's farthest
    plan and the one period shorter's (then ``M0`` at rest: a plan of ``K`` periods too), which
    reach either side of ``theta``: zero residual at ``theta``, every limit kept."""
    K = _reach_steps(p, omega, dt, n_sub, limits, task, theta)
    far, u_far = _farthest(p, omega, dt, n_sub, limits, task, K)
    near, u_near = _farthest(p, omega, dt, n_sub, limits, task, K - 1) if K > 1 else (-math.inf, None)
    # (no plan one period shorter to mix with: the LP at K; else near < theta, by _reach_steps)
    if u_near is None:
        res = _solve(p, omega, K, dt, n_sub, False, limits, task, theta)
        if res.status != 0:
            raise ValueError(
                f"no zero-residual plan of {K * dt:.2f} s to {math.degrees(theta):.2f} degrees under {limits}"
            )
        u = res.x
    else:
        lam = min(1.0, (theta - near) / (far - near))
        u = lam * u_far + (1.0 - lam) * np.r_[u_near, p.M0 / p.M_max]
    A, b = _terminal_system(p, omega, K, dt, n_sub, task, theta)
    return LPPlan(
        commands=u * p.M_max, seconds=K * dt, steps=K, terminal_error=float(np.abs(A @ u - b).max())
    )
