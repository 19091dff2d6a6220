"""Equations of motion of the slewing mechanism (spec §1) and its drives (spec §3).

Pure functions of (state, parameters, input), batched over any leading axes, float64.

State layout (last axis):

==========  =====================================================================
index       meaning
==========  =====================================================================
0..3        generalised coordinates ``q = (alpha, beta, phi, psi)`` [rad]
4..7        their rates ``q' = (alpha', beta', phi', psi')`` [rad/s]
8           drive torque ``M`` [N m]
9           (direct-on-line motor only) the second electromagnetic state ``U`` [N m]
==========  =====================================================================

The torque-controlled drive's state has 9 entries (:data:`N_TORQUE`), the
direct-on-line motor's 10 (:data:`N_DIRECT`).
"""

from __future__ import annotations

import numpy as np

from .params import CraneParams

#: Slices and indices into the state vector.
Q = slice(0, 4)
QD = slice(4, 8)
I_M = 8
I_U = 9
N_TORQUE = 9
N_DIRECT = 10


# --------------------------------------------------------------------------- kinematics
def rope_deviations(q: np.ndarray, p: CraneParams) -> tuple[np.ndarray, np.ndarray]:
    """Rope deviations from the vertical ``(nu1, nu)`` [rad] (eq. 5)."""
    nu1 = (q[..., 1] - q[..., 2]) * p.rho / p.l1  # eq. 5, gripper rope
    nu = (q[..., 2] - q[..., 3]) * p.rho / p.l  # eq. 5, payload rope
    return nu1, nu


def offsets(q: np.ndarray, p: CraneParams) -> tuple[np.ndarray, np.ndarray]:
    """Horizontal offsets from the jib head's plumb line ``(d_g, d_p)`` [m] (spec §1).

    ``d_g = l1 nu1 = rho (beta - phi)``, ``d_p = l1 nu1 + l nu = rho (beta - psi)``.
    """
    return p.rho * (q[..., 1] - q[..., 2]), p.rho * (q[..., 1] - q[..., 3])


def elastic_torque(q: np.ndarray, qd: np.ndarray, p: CraneParams) -> np.ndarray:
    """Elastic torque in the transmission ``Mc = c (alpha-beta) + b2 (alpha'-beta')`` [N m] (spec §1)."""
    return p.c * (q[..., 0] - q[..., 1]) + p.b2 * (qd[..., 0] - qd[..., 1])


# --------------------------------------------------------------------------- mechanics
def accelerations(q: np.ndarray, qd: np.ndarray, M: np.ndarray, p: CraneParams) -> np.ndarray:
    """Generalised accelerations ``q''`` from eq. 16 (linear pendulum, with damping).

    Args:
        q: positions ``(..., 4)`` [rad].
        qd: rates ``(..., 4)`` [rad/s].
        M: drive torque ``(...)`` [N m].
        p: parameters.

    Returns:
        ``(..., 4)`` array of ``(alpha'', beta'', phi'', psi'')`` [rad/s^2].
    """
    Mc = elastic_torque(q, qd, p)
    # gripper-rope and payload-rope torques about the slewing axis (eq. 16's pendulum terms)
    F1 = p.k1 * (q[..., 1] - q[..., 2]) + p.b1_red * (qd[..., 1] - qd[..., 2])
    F2 = p.k2 * (q[..., 2] - q[..., 3]) + p.b_red * (qd[..., 2] - qd[..., 3])
    return np.stack(
        [
            (M - Mc) / p.J0,  # eq. 16, row 1: J0 alpha'' = M - c(alpha-beta) - b2(alpha'-beta')
            (Mc - p.M0 - F1) / p.J,  # eq. 16, row 2: J beta'' = -M0 + Mc - F1
            (F1 - F2) / (p.m1 * p.rho**2),  # eq. 16, row 3: m1 rho^2 phi'' = F1 - F2
            F2 / (p.m * p.rho**2),  # eq. 16, row 4: m rho^2 psi'' = F2
        ],
        axis=-1,
    )


def energy(q: np.ndarray, qd: np.ndarray, p: CraneParams) -> np.ndarray:
    """Mechanical energy ``T + Pi`` [J] that eq. 16 conserves without damping and drive (spec §1).

    ``T`` is eq. 2; ``Pi`` is eq. 3 with ``1 - cos x ≈ x^2/2`` (the quadratic potential).
    """
    Mq, _, _ = p.matrices()
    T = 0.5 * np.sum(np.diag(Mq) * qd**2, axis=-1)  # eq. 2
    nu1, nu = rope_deviations(q, p)
    Pi = (  # eq. 3, quadratic form
        0.5 * p.c * (q[..., 0] - q[..., 1]) ** 2
        + 0.5 * (p.m1 + p.m) * p.g * p.l1 * nu1**2
        + 0.5 * p.m * p.g * p.l * nu**2
    )
    return T + Pi


def dissipated_power(qd: np.ndarray, p: CraneParams) -> np.ndarray:
    """Power dissipated by damping, ``2 R`` [W] (eq. 4, Rayleigh's function)."""
    _, Bq, _ = p.matrices()
    return np.einsum("...i,ij,...j->...", qd, Bq, qd)


def external_power(qd: np.ndarray, M: np.ndarray, p: CraneParams) -> np.ndarray:
    """Power of the external torques: drive ``M alpha'`` minus resistance ``M0 beta'`` [W]."""
    return M * qd[..., 0] - p.M0 * qd[..., 1]


# --------------------------------------------------------------------------- drives
def induction_motor_rates(
    M: np.ndarray, U: np.ndarray, alpha_d: np.ndarray, p: CraneParams
) -> tuple[np.ndarray, np.ndarray]:
    """Dynamic mechanical characteristic of the direct-on-line induction motor (spec §3).

    Two-state form with slip ``s = 1 - alpha'/omega0``::

        M' = -Omega sk M + Omega s (U + 2 Mk)
        U' = -Omega sk U - Omega s M

    Its steady state is Kloss's formula ``M = 2 Mk s sk / (s^2 + sk^2)``.
    """
    s = 1.0 - alpha_d / p.omega0
    dM = -p.Omega * p.sk * M + p.Omega * s * (U + 2.0 * p.Mk)
    dU = -p.Omega * p.sk * U - p.Omega * s * M
    return dM, dU


def kloss_torque(s: np.ndarray, p: CraneParams) -> np.ndarray:
    """Kloss's static torque-slip characteristic ``2 Mk s sk / (s^2 + sk^2)`` [N m] (spec §3)."""
    return 2.0 * p.Mk * s * p.sk / (s**2 + p.sk**2)


def clip_command(M_cmd: np.ndarray, p: CraneParams) -> np.ndarray:
    """The torque limit of the torque-controlled drive, ``|M_cmd| <= M_max`` (spec §3)."""
    return np.clip(M_cmd, -p.M_max, p.M_max)


def torque_drive_rate(M: np.ndarray, M_cmd: np.ndarray, p: CraneParams) -> np.ndarray:
    """Current loop of the torque-controlled drive, ``M' = (M_cmd - M)/tau_M`` (spec §3).

    ``M_cmd`` is taken as given; apply :func:`clip_command` first to enforce the limit.
    """
    return (M_cmd - M) / p.tau_M


# --------------------------------------------------------------------------- full systems
def torque_drive_rhs(x: np.ndarray, M_cmd: np.ndarray, p: CraneParams) -> np.ndarray:
    """Time derivative of the 9-entry state with the torque-controlled drive (eq. 16 + spec §3)."""
    q, qd, M = x[..., Q], x[..., QD], x[..., I_M]
    qdd = accelerations(q, qd, M, p)
    dM = torque_drive_rate(M, M_cmd, p)
    return np.concatenate([qd, qdd, dM[..., None]], axis=-1)


def direct_start_rhs(x: np.ndarray, p: CraneParams) -> np.ndarray:
    """Time derivative of the 10-entry state with the direct-on-line motor (eq. 16 + spec §3)."""
    q, qd, M, U = x[..., Q], x[..., QD], x[..., I_M], x[..., I_U]
    qdd = accelerations(q, qd, M, p)
    dM, dU = induction_motor_rates(M, U, qd[..., 0], p)
    return np.concatenate([qd, qdd, dM[..., None], dU[..., None]], axis=-1)


def initial_state(p: CraneParams, drive: str = "torque", batch_shape: tuple[int, ...] = ()) -> np.ndarray:
    """State at rest, eq. 17: ``alpha = M0/c``, every other position and rate zero.

    The torque-controlled drive starts at ``M = M0`` (the brake holds the pre-strained
    transmission); the direct-on-line motor at ``M = 0``, ``U = -2 Mk`` (spec §3).
    """
    if drive == "torque":
        x = np.zeros((*batch_shape, N_TORQUE))
        x[..., I_M] = p.M0
    elif drive == "direct":
        x = np.zeros((*batch_shape, N_DIRECT))
        x[..., I_U] = -2.0 * p.Mk
    else:
        raise ValueError(f"drive must be 'torque' or 'direct', got {drive!r}")
    x[..., 0] = p.M0 / p.c  # eq. 17
    return x


def linear_torque_drive_system(p: CraneParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The torque-drive system as ``x' = A x + b M_cmd + f`` (it is affine in ``x`` and ``M_cmd``).

    The matrices are read off :func:`torque_drive_rhs` itself (one source of truth):
    ``f = rhs(0, 0)``, ``A[:, j] = rhs(e_j, 0) - f``, ``b = rhs(0, 1) - f``.

    Returns:
        ``(A, b, f)`` with shapes ``(9, 9)``, ``(9,)``, ``(9,)``.
    """
    n = N_TORQUE
    probes = np.vstack([np.zeros((1, n)), np.eye(n), np.zeros((1, n))])
    cmds = np.zeros(n + 2)
    cmds[-1] = 1.0
    out = torque_drive_rhs(probes, cmds, p)
    f = out[0]
    return (out[1 : n + 1] - f).T, out[-1] - f, f
