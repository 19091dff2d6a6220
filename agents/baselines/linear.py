"""Linear design models of the torque-controlled drive (spec §1, §3) for the classical baselines.

The relative coordinates ``z = (alpha-beta, beta-phi, phi-psi, alpha', beta', phi', psi', M)`` and
the plant's control-period map in them (:func:`relative_model`) live in :mod:`crane_env.limit.linear`,
with the LP limit they serve too; their names are re-exported here. This module adds what only the
baselines use: the rigid inertia, the discrete map's oscillatory modes and their share in the ropes.
"""

from __future__ import annotations

import numpy as np

from crane_env import CraneParams
from crane_env.limit.linear import (  # noqa: F401  (the names of agents.baselines.linear)
    REL_NAMES,
    Z_ALPHA_D,
    Z_BETA_D,
    Z_GRIP,
    Z_M,
    Z_PAY,
    Z_PHI_D,
    Z_PSI_D,
    Z_TWIST,
    RelativeModel,
    full_state,
    full_transform,
    relative_model,
    relative_state,
    steady_motion,
    tolerance_scale,
)
from crane_env.tasks.base import rigid_inertia


def total_inertia(p: CraneParams) -> float:
    """Rigid-body inertia about the slewing axis, ``J0 + J + (m1+m) rho^2`` [kg m^2] (trace of ``Mq``;
    :func:`crane_env.tasks.base.rigid_inertia`, the one definition)."""
    return rigid_inertia(p)


def discrete_modes(Phi: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Oscillatory modes of a discrete map: natural frequency [rad/s], damping ratio, eigenvector.

    Each eigenvalue ``lambda`` with ``Im > 0`` is mapped to ``s = ln(lambda)/dt``;
    ``omega_n = |s|``, ``zeta = -Re(s)/|s|``. Sorted by frequency.
    """
    lam, vec = np.linalg.eig(Phi)
    keep = lam.imag > 1e-9
    s = np.log(lam[keep].astype(complex)) / dt
    wn = np.abs(s)
    order = np.argsort(wn)
    return wn[order], (-s.real / wn)[order], vec[:, keep][:, order]


def pendulum_share(vec: np.ndarray, p: CraneParams) -> np.ndarray:
    """Share of a mode's potential energy stored in the two ropes (vs the transmission), ``0..1``.

    ``vec`` holds eigenvectors in relative coordinates (rows ``z``, possibly augmented) as columns.
    """
    grip = p.k1 * np.abs(vec[Z_GRIP]) ** 2
    pay = p.k2 * np.abs(vec[Z_PAY]) ** 2
    twist = p.c * np.abs(vec[Z_TWIST]) ** 2
    return (grip + pay) / (grip + pay + twist)
