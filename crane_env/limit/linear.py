"""The relative coordinates of the plant and its control-period map in them (spec §1, §3): the
linear model of the LP limit (:mod:`crane_env.limit`) and of the classical baselines
(:mod:`agents.baselines.linear` re-exports it).

The absolute slewing angle never enters eq. 16 (only differences of angles do), so the
controllers and the LP plan work in *relative coordinates*::

    z = (alpha-beta, beta-phi, phi-psi, alpha', beta', phi', psi', M)

in which the steady motion at ``omega*`` (spec §4) is an equilibrium, reached with
``M_cmd = M0``: ``alpha-beta = M0/c``, ``beta-phi = phi-psi = 0``, all rates ``omega*``,
``M = M0``. :func:`relative_model` reads the 50 ms map of :func:`crane_env.torque_drive_plant`
(RK4's affine map, one source of truth) in these coordinates.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import metrics
from ..params import CraneParams
from ..simulate import CONTROL_DT, N_SUBSTEPS, torque_drive_plant

#: Names of the relative coordinates ``z`` (see the module docstring).
REL_NAMES = ("alpha-beta", "beta-phi", "phi-psi", "alpha_d", "beta_d", "phi_d", "psi_d", "M")
#: Indices into ``z``.
Z_TWIST, Z_GRIP, Z_PAY, Z_ALPHA_D, Z_BETA_D, Z_PHI_D, Z_PSI_D, Z_M = range(8)


def full_transform() -> np.ndarray:
    """``(9, 9)`` matrix ``T`` with ``T x = (beta, z)``: invertible, so ``x = T^-1 (beta, z)``."""
    T = np.zeros((9, 9))
    T[0, 1] = 1.0  # beta
    T[1, 0], T[1, 1] = 1.0, -1.0  # alpha - beta
    T[2, 1], T[2, 2] = 1.0, -1.0  # beta - phi
    T[3, 2], T[3, 3] = 1.0, -1.0  # phi - psi
    T[4:, 4:] = np.eye(5)  # rates and M
    return T


_T = full_transform()
_T_INV = np.linalg.inv(_T)


def relative_state(x: np.ndarray) -> np.ndarray:
    """Relative coordinates ``z`` ``(..., 8)`` of plant states ``x`` ``(..., 9)``."""
    return np.asarray(x, dtype=np.float64) @ _T[1:].T


def full_state(z: np.ndarray, beta: np.ndarray | float = 0.0) -> np.ndarray:
    """Plant states ``x`` ``(..., 9)`` from relative coordinates ``z`` and the absolute angle ``beta``."""
    z = np.asarray(z, dtype=np.float64)
    w = np.concatenate([np.broadcast_to(beta, z.shape[:-1])[..., None], z], axis=-1)
    return w @ _T_INV.T


def steady_motion(p: CraneParams, omega: float) -> np.ndarray:
    """Relative coordinates of the steady motion at speed ``omega`` under ``M0`` (spec §4's target)."""
    return np.array([p.M0 / p.c, 0.0, 0.0, omega, omega, omega, omega, p.M0])


def tolerance_scale(p: CraneParams, omega: float) -> np.ndarray:
    """A natural unit of each relative coordinate: the spec §4 tolerances where there is one.

    Offsets ``5 cm`` (as angles ``0.05/rho``), rates ``2 %`` of ``omega``, twist and torque by ``M_max``.
    """
    off = metrics.OFFSET_TOL / p.rho
    spd = metrics.SPEED_TOL * omega
    return np.array([p.M_max / p.c, off, off, spd, spd, spd, spd, p.M_max])


@dataclass(frozen=True)
class RelativeModel:
    """The plant's control-period map in relative coordinates: ``z+ = F z + g M_cmd + h``.

    Attributes:
        params: design parameters; dt: control period [s]; omega: target speed [rad/s].
        F: ``(8, 8)``; g: ``(8,)`` response to the held command [1/(N m)]; h: ``(8,)`` constant.
        target: the steady motion at ``omega`` (an equilibrium: ``F target + g M0 + h = target``).
        scale: :func:`tolerance_scale`, for conditioning and weights.
        beta_row, beta_g, beta_h: the slew angle's step, ``beta+ = beta + beta_row z + beta_g M_cmd + beta_h``
            (for tasks with a target angle, the move).
    """

    params: CraneParams
    dt: float
    omega: float
    F: np.ndarray
    g: np.ndarray
    h: np.ndarray
    target: np.ndarray
    scale: np.ndarray
    beta_row: np.ndarray
    beta_g: float
    beta_h: float

    def error(self, x: np.ndarray) -> np.ndarray:
        """Deviation ``z - target`` of plant states ``x`` ``(..., 9)`` from the steady motion."""
        return relative_state(x) - self.target


@lru_cache(maxsize=128)
def relative_model(
    p: CraneParams, omega: float | None = None, dt: float = CONTROL_DT, n_sub: int = N_SUBSTEPS
) -> RelativeModel:
    """The :class:`RelativeModel` of parameters ``p`` (cached), target speed ``omega`` (default
    ``omega*``)."""
    omega = p.omega_star if omega is None else float(omega)
    aff = torque_drive_plant(p, dt, n_sub).affine
    W = _T @ aff.Phi @ _T_INV
    # nothing depends on the absolute angle: the beta column is e_0
    assert np.allclose(W[1:, 0], 0.0, atol=1e-12), "eq. 16 must not depend on the absolute angle"
    return RelativeModel(
        params=p,
        dt=float(dt),
        omega=omega,
        F=W[1:, 1:].copy(),
        g=(_T @ aff.gamma_u)[1:].copy(),
        h=(_T @ aff.gamma_c)[1:].copy(),
        target=steady_motion(p, omega),
        scale=tolerance_scale(p, omega),
        beta_row=W[0, 1:].copy(),
        beta_g=float((_T @ aff.gamma_u)[0]),
        beta_h=float((_T @ aff.gamma_c)[0]),
    )
