"""Rollouts: simulate a start-up and return every channel as time series (spec §1, §3).

Two drives share one mechanical model (:mod:`crane_env.dynamics`):

* the direct-on-line induction motor, nonlinear, integrated by plain RK4
  (:func:`simulate_direct_start`, step <= 1 ms, spec §3);
* the torque-controlled drive, linear with the command held over a control step,
  advanced by RK4's precomputed affine map (:class:`TorqueDrivePlant`,
  :func:`simulate_commands`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import lru_cache

import numpy as np

from . import dynamics as dyn
from .integrators import AffineStep, rk4_affine_map, rk4_integrate
from .params import CraneParams

#: Default control period of the torque-controlled drive [s] and RK4 substeps in it.
CONTROL_DT = 0.05
N_SUBSTEPS = 10


@dataclass(frozen=True)
class Rollout:
    """Every channel of a simulated start-up; time is axis 0, any batch axes follow.

    Positions in rad, rates in rad/s, accelerations in rad/s^2, offsets in m, torques in
    N m, power in W.
    """

    t: np.ndarray
    alpha: np.ndarray
    beta: np.ndarray
    phi: np.ndarray
    psi: np.ndarray
    alpha_d: np.ndarray
    beta_d: np.ndarray
    phi_d: np.ndarray
    psi_d: np.ndarray
    alpha_dd: np.ndarray
    beta_dd: np.ndarray
    phi_dd: np.ndarray
    psi_dd: np.ndarray
    nu1: np.ndarray
    nu: np.ndarray
    d_g: np.ndarray
    d_p: np.ndarray
    M: np.ndarray
    Mc: np.ndarray
    P: np.ndarray

    @classmethod
    def from_states(cls, t: np.ndarray, x: np.ndarray, p: CraneParams) -> Rollout:
        """Derive every channel from states ``x`` of shape ``(T, ..., >=9)`` at times ``t``."""
        q, qd, M = x[..., dyn.Q], x[..., dyn.QD], x[..., dyn.I_M]
        qdd = dyn.accelerations(q, qd, M, p)
        nu1, nu = dyn.rope_deviations(q, p)
        d_g, d_p = dyn.offsets(q, p)
        names = ("alpha", "beta", "phi", "psi")
        series = {n: q[..., i] for i, n in enumerate(names)}
        series |= {n + "_d": qd[..., i] for i, n in enumerate(names)}
        series |= {n + "_dd": qdd[..., i] for i, n in enumerate(names)}
        return cls(
            t=np.asarray(t, dtype=np.float64),
            nu1=nu1,
            nu=nu,
            d_g=d_g,
            d_p=d_p,
            M=M,
            Mc=dyn.elastic_torque(q, qd, p),
            P=M * qd[..., 0],  # drive power P = M alpha' (spec §1)
            **series,
        )

    def as_dict(self) -> dict[str, np.ndarray]:
        """Channels by name."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


def _check_time(name: str, value: float) -> float:
    value = float(value)
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return value


def _n_steps(t_end: float, h: float, name: str = "h") -> int:
    n = round(_check_time("t_end", t_end) / _check_time(name, h))
    if abs(n * h - t_end) > 1e-9 * max(1.0, t_end):
        raise ValueError(f"t_end ({t_end}) must be a whole number of steps {name}={h}")
    return n


def simulate_direct_start(p: CraneParams, t_end: float = 30.0, h: float = 1e-3) -> Rollout:
    """The paper's direct-on-line start from eq. 17, plain RK4 at step ``h`` (spec §3).

    ``h`` must be small: the electromagnetic mode makes explicit RK4 unstable above
    ~8.5 ms and inaccurate above ~1 ms.
    """
    n = _n_steps(t_end, h)
    x = rk4_integrate(_direct_start_rhs_single(p), dyn.initial_state(p, "direct"), h, n)
    return Rollout.from_states(np.arange(n + 1) * h, x, p)


def _direct_start_rhs_single(p: CraneParams) -> Callable[[np.ndarray], np.ndarray]:
    """:func:`~crane_env.dynamics.direct_start_rhs` specialised to one unbatched state, for speed.

    The mechanical rows (eq. 16) are affine in ``(q, q', M)``: they are read off
    :func:`~crane_env.dynamics.linear_torque_drive_system` (one source of truth) and cost one
    matrix-vector product; the motor rows call :func:`~crane_env.dynamics.induction_motor_rates`.
    Equal to ``direct_start_rhs`` to rounding (tests/test_physics.py checks it).
    """
    A, _, f = dyn.linear_torque_drive_system(p)
    A_mech = np.ascontiguousarray(A[:8])  # rows q', q'' of the 9-state system; its M row is dropped
    f_mech = f[:8].copy()

    def rhs(x: np.ndarray) -> np.ndarray:
        out = np.empty(dyn.N_DIRECT)
        np.matmul(A_mech, x[: dyn.N_TORQUE], out=out[:8])
        out[:8] += f_mech
        out[dyn.I_M], out[dyn.I_U] = dyn.induction_motor_rates(x[dyn.I_M], x[dyn.I_U], x[4], p)
        return out

    return rhs


@dataclass(frozen=True)
class TorqueDrivePlant:
    """The torque-controlled drive plant over one control period, precomputed (spec §3).

    ``step(x, M_cmd)`` clips the command to ``|M_cmd| <= M_max`` and applies RK4's
    affine map over ``n_sub`` substeps of ``dt/n_sub`` (the same numbers as the substeps).
    """

    params: CraneParams
    dt: float
    n_sub: int
    affine: AffineStep

    def step(self, x: np.ndarray, M_cmd: np.ndarray) -> np.ndarray:
        """State after one control period with ``M_cmd`` held (batched)."""
        return self.affine(x, dyn.clip_command(M_cmd, self.params))

    def substeps(self, x: np.ndarray, M_cmd: np.ndarray) -> np.ndarray:
        """States after each substep of one control period, shape ``(n_sub, ..., 9)``."""
        return self.affine.substeps(x, dyn.clip_command(M_cmd, self.params))


@lru_cache(maxsize=256)
def torque_drive_plant(p: CraneParams, dt: float = CONTROL_DT, n_sub: int = N_SUBSTEPS) -> TorqueDrivePlant:
    """Build (and cache) the :class:`TorqueDrivePlant` for parameters ``p``."""
    dt = _check_time("dt", dt)
    A, b, f = dyn.linear_torque_drive_system(p)
    return TorqueDrivePlant(p, dt, int(n_sub), rk4_affine_map(A, b, f, dt / n_sub, n_sub))


def simulate_commands(
    p: CraneParams,
    commands: np.ndarray,
    dt: float = CONTROL_DT,
    n_sub: int = N_SUBSTEPS,
    x0: np.ndarray | None = None,
) -> Rollout:
    """Replay torque commands (held ``dt`` each) on the torque-controlled drive.

    Args:
        commands: ``(K, ...)`` commanded torques [N m], one per control period (clipped
            to ``M_max``); trailing axes are batch axes.
        x0: initial state ``(..., 9)``; eq. 17 with ``M = M0`` by default.

    Returns:
        A :class:`Rollout` sampled at every RK4 substep, ``K*n_sub + 1`` samples.
    """
    commands = np.asarray(commands, dtype=np.float64)
    if not np.all(np.isfinite(commands)):
        raise ValueError("commands must be finite")
    plant = torque_drive_plant(p, dt, n_sub)
    x = dyn.initial_state(p, "torque", commands.shape[1:]) if x0 is None else np.asarray(x0, np.float64)
    out = [x[None]]
    for u in commands:
        subs = plant.substeps(x, u)
        out.append(subs)
        x = subs[-1]
    X = np.concatenate(out, axis=0)
    return Rollout.from_states(np.arange(X.shape[0]) * (dt / n_sub), X, p)


def simulate_feedback(
    p: CraneParams,
    controller: Callable[[float, np.ndarray], np.ndarray],
    t_end: float,
    dt: float = CONTROL_DT,
    n_sub: int = N_SUBSTEPS,
    x0: np.ndarray | None = None,
) -> tuple[Rollout, np.ndarray]:
    """Closed loop on the torque-controlled drive: ``M_cmd = controller(t, x)`` each period.

    Returns the rollout (sampled at every substep) and the commands ``(K, ...)``.
    """
    K = _n_steps(t_end, dt, "dt")
    plant = torque_drive_plant(p, dt, n_sub)
    x = dyn.initial_state(p, "torque") if x0 is None else np.asarray(x0, np.float64)
    out, cmds = [x[None]], []
    for k in range(K):
        u = dyn.clip_command(np.asarray(controller(k * dt, x), dtype=np.float64), p)
        subs = plant.substeps(x, u)
        out.append(subs)
        cmds.append(u)
        x = subs[-1]
    X = np.concatenate(out, axis=0)
    return Rollout.from_states(np.arange(X.shape[0]) * (dt / n_sub), X, p), np.asarray(cmds)
