"""The paper-style references, the ``direct`` baseline of each task (spec §4, §8).

* Start-up (:class:`DirectStart`): the induction motor is switched onto the grid: no controller,
  the motor's dynamic mechanical characteristic (spec §3) drives the crane, simulated by the same
  core (:func:`crane_env.simulate_direct_start`, RK4 at 1 ms). Its rollout therefore does not come
  from the torque-drive env; :meth:`DirectStart.rollout` provides it and the evaluation scores it
  with the same metrics.
* Stop (:class:`DirectStop`): the drive steps at once to ``-M_max`` (a brake applied in one go)
  until the crane stands, then holds ``M0``.
* Move (:class:`DirectMove`): what on/off controls give: full torque up to ``omega*``, hold
  ``omega*``, full braking torque timed so that a rigid crane stops at ``theta``, then ``M0``.

The stop's and the move's switching instants are those of a *rigid* crane (the rigid body of
eq. 16 with the drive's current loop, :func:`rigid_map`), with the one control period that
contains a switch commanding the torque that makes the rigid crane end exactly at rest (and at
``theta``): open-loop schedules, so that the elastic plant shows what they leave swinging.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import expm

from crane_env import CONTROL_DT, CraneParams, Rollout, simulate_direct_start
from crane_env import dynamics as dyn
from crane_env.tasks.base import rigid_inertia

from ..base import Controller, ScheduleController

#: RK4 step of the direct start [s] (spec §3: h <= 1 ms for accuracy).
DIRECT_STEP = 1e-3


class DirectStart(Controller):
    """Direct-on-line start of the induction motor (spec §3), the paper's reference case.

    ``predict`` (for use in the torque-drive env) returns the motor's *static* characteristic,
    Kloss's torque at the current slip -- a quasi-static imitation; the evaluation uses the
    exact dynamic motor model through :meth:`rollout`.
    """

    name = "direct"
    tasks = ("start",)

    def torque(self, k, x, memory):
        s = 1.0 - x[:, 4] / self.params.omega0
        return dyn.kloss_torque(s, self.params), memory

    def rollout(self, params: CraneParams, horizon: float) -> Rollout:
        """The direct start on the plant ``params`` (its own motor constants) over ``horizon`` s."""
        return simulate_direct_start(params, horizon, DIRECT_STEP)


# --------------------------------------------------------------------------- the rigid crane
def rigid_map(p: CraneParams, dt: float = CONTROL_DT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rigid crane over one control period with the command held, exactly (matrix exponential):
    ``r+ = A r + b M_cmd + c`` for ``r = (beta, beta', M)``, ``J_tot beta'' = M - M0`` (eq. 16 with every
    angle equal), ``M' = (M_cmd - M)/tau_M`` (spec §3)."""
    J = rigid_inertia(p)
    Ac = np.zeros((5, 5))  # (beta, beta', M, M_cmd, 1)
    Ac[0, 1] = 1.0
    Ac[1, 2], Ac[1, 4] = 1.0 / J, -p.M0 / J
    Ac[2, 2], Ac[2, 3] = -1.0 / p.tau_M, 1.0 / p.tau_M
    E = expm(Ac * dt)
    return E[:3, :3], E[:3, 3], E[:3, 4]


def rigid_final(p: CraneParams, r: np.ndarray) -> np.ndarray:
    """Where the rigid crane ``r = (beta, beta', M)`` ends when the drive holds ``M0`` from now on:
    ``(beta_inf, beta'_inf)`` if ``beta'_inf = 0`` (``M`` relaxes to ``M0`` with ``tau_M``, adding
    ``(M - M0) tau_M / J_tot`` to the speed and ``-(M - M0) tau_M^2 / J_tot`` to the angle beyond
    the coasting at ``beta'_inf``)."""
    J = rigid_inertia(p)
    dM = r[..., 2] - p.M0
    return np.stack([r[..., 0] - dM * p.tau_M**2 / J, r[..., 1] + dM * p.tau_M / J], axis=-1)


def _rigid_run(p: CraneParams, commands: np.ndarray, r0: np.ndarray, dt: float) -> np.ndarray:
    A, b, c = rigid_map(p, dt)
    r = np.asarray(r0, dtype=np.float64)
    for u in commands:
        r = A @ r + b * u + c
    return r


def _solve_partials(p, template, free, r0, goals, dt) -> np.ndarray | None:
    """The schedule ``template`` with its entries ``free`` set so that :func:`rigid_final` of the run
    equals ``goals`` (one per free entry: ``(index into (beta_inf, beta'_inf), value)``); ``None`` if a
    solved entry leaves ``[-M_max, M_max]``."""
    base = np.array(template, dtype=np.float64)
    base[free] = 0.0

    def final(u):
        return rigid_final(p, _rigid_run(p, u, r0, dt))

    f0 = final(base)
    J = np.empty((len(goals), len(free)))
    for j, i in enumerate(free):  # (affine: one probe per free entry)
        e = base.copy()
        e[i] = 1.0
        J[:, j] = (final(e) - f0)[[g for g, _ in goals]]
    rhs = np.array([v for _, v in goals]) - f0[[g for g, _ in goals]]
    u = np.linalg.solve(J, rhs)
    if np.any(np.abs(u) > p.M_max * (1.0 + 1e-9)):
        return None
    base[free] = u
    return base


def direct_stop_commands(p: CraneParams, w: float, dt: float = CONTROL_DT) -> np.ndarray:
    """The direct stop's commands: ``-M_max`` for whole periods, then the period that brings the
    rigid crane slewing at ``w`` to rest exactly (after it, ``M0``)."""
    n = int(rigid_inertia(p) * w / ((p.M_max + p.M0) * dt))
    r0 = np.array([0.0, w, p.M0])
    for k in (n, n - 1, n + 1, n - 2):
        u = _solve_partials(p, [-p.M_max] * k + [0.0], [k], r0, [(1, 0.0)], dt) if k >= 0 else None
        if u is not None:
            return u
    raise ValueError("no direct stop schedule found")  # (not reached for valid parameters)


def direct_move_commands(p: CraneParams, w: float, theta: float, dt: float = CONTROL_DT) -> np.ndarray:
    """The direct move's commands: ``M_max`` up to ``w``, ``M0`` (cruise), ``-M_max`` to rest, then
    ``M0``: whole periods, with the three periods that contain a switch commanding what makes the
    rigid crane cruise at exactly ``w`` and stop exactly at ``theta`` [rad]."""
    J = rigid_inertia(p)
    t_up, t_down = J * w / (p.M_max - p.M0), J * w / (p.M_max + p.M0)
    n_up, n_down = int(t_up / dt), int(t_down / dt)
    cruise = (theta - 0.5 * w * (t_up + t_down)) / (w * dt)
    r0 = np.array([0.0, 0.0, p.M0])
    for du in (0, -1, 1):
        for dc in (0, -1, 1, -2, 2):
            n_c = math.floor(cruise) + dc
            a, b = n_up + du, n_down + du
            if min(a, b, n_c) < 0:
                continue
            template = [p.M_max] * a + [0.0] + [p.M0] * n_c + [0.0] + [-p.M_max] * b + [0.0]
            # the accelerating period sets the cruise speed, then the braking ones position and rest
            up = _solve_partials(p, [*template[: a + 1], p.M0], [a], r0, [(1, w)], dt)
            if up is None:
                continue
            template[a] = up[a]
            u = _solve_partials(p, template, [a + 1 + n_c, len(template) - 1], r0, [(0, theta), (1, 0.0)], dt)
            if u is not None:
                return u
    raise ValueError(
        f"no direct move schedule found for theta={theta!r} rad (too short a move for full torque)"
    )


class DirectStop(ScheduleController):
    """The direct stop (spec §8): ``-M_max`` at once until the crane stands, then ``M0``; timed on the
    rigid crane (:func:`direct_stop_commands`)."""

    name = "direct"
    tasks = ("stop",)

    def __init__(self, params: CraneParams | None = None, **kwargs):
        from crane_env import DEFAULT_PARAMS

        p = DEFAULT_PARAMS if params is None else params
        w = kwargs.get("target_speed") or p.omega_star
        super().__init__(direct_stop_commands(p, w, kwargs.get("dt", CONTROL_DT)), p, **kwargs)


class DirectMove(ScheduleController):
    """The direct move (spec §8): full torque to ``omega*``, hold, full braking timed for a rigid crane
    to stop at ``theta``, then ``M0`` (:func:`direct_move_commands`)."""

    name = "direct"
    tasks = ("move",)

    def __init__(self, params: CraneParams | None = None, **kwargs):
        from crane_env import DEFAULT_PARAMS

        p = DEFAULT_PARAMS if params is None else params
        w = kwargs.get("target_speed") or p.omega_star
        super().__init__(
            direct_move_commands(p, w, kwargs.get("theta", 0.0), kwargs.get("dt", CONTROL_DT)), p, **kwargs
        )


def make_direct(params: CraneParams | None = None, **kwargs) -> Controller:
    """The ``direct`` baseline of the task in ``kwargs`` (the start-up's by default)."""
    from crane_env.tasks import make_task

    cls = {"start": DirectStart, "stop": DirectStop, "move": DirectMove}[make_task(kwargs.get("task")).name]
    return cls(params, **kwargs)
