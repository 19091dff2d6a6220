"""Fixed-step classical Runge-Kutta (RK4), batched, and its exact affine form for linear systems.

For a linear system with the input held, ``x' = A x + g`` (``g`` constant), one RK4 step
of size ``h`` is exactly the affine map (expanding the four stages)::

    x+ = P(hA) x + h Q(hA) g,   P(z) = 1 + z + z^2/2 + z^3/6 + z^4/24,
                                Q(z) = 1 + z/2 + z^2/6 + z^3/24

and ``n`` substeps compose to another affine map. :func:`rk4_affine_map` precomputes
it, so a whole control step costs one matrix-vector product and gives the same
numbers as the ``n`` RK4 substeps, to rounding.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Rhs = Callable[..., np.ndarray]


def rk4_step(f: Rhs, x: np.ndarray, h: float, *args) -> np.ndarray:
    """One classical RK4 step of ``x' = f(x, *args)``, batched over leading axes of ``x``."""
    k1 = f(x, *args)
    k2 = f(x + 0.5 * h * k1, *args)
    k3 = f(x + 0.5 * h * k2, *args)
    k4 = f(x + h * k3, *args)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def rk4_integrate(f: Rhs, x0: np.ndarray, h: float, n_steps: int, *args) -> np.ndarray:
    """Integrate ``n_steps`` RK4 steps from ``x0``; returns every state, shape ``(n_steps+1, *x0.shape)``."""
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"step h must be positive and finite, got {h!r}")
    out = np.empty((n_steps + 1, *np.shape(x0)))
    out[0] = x0
    x = np.asarray(x0, dtype=np.float64)
    for k in range(n_steps):
        x = rk4_step(f, x, h, *args)
        out[k + 1] = x
    return out


@dataclass(frozen=True)
class AffineStep:
    """Precomputed RK4 update over a control step: ``x+ = Phi x + gamma_u u + gamma_c``.

    Attributes:
        Phi: ``(n, n)`` state transition.
        gamma_u: ``(n,)`` response to the held input ``u``.
        gamma_c: ``(n,)`` response to the constant term.
        Phi_sub, gamma_u_sub, gamma_c_sub: the same for the states after each substep,
            shapes ``(k, n, n)``, ``(k, n)``, ``(k, n)`` (the last equals the full step).
        h: substep [s]; n_sub: substeps per control step.
    """

    Phi: np.ndarray
    gamma_u: np.ndarray
    gamma_c: np.ndarray
    Phi_sub: np.ndarray
    gamma_u_sub: np.ndarray
    gamma_c_sub: np.ndarray
    h: float
    n_sub: int

    def __call__(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """State after the control step, batched: ``x`` ``(..., n)``, ``u`` ``(...)``."""
        return x @ self.Phi.T + np.multiply.outer(u, self.gamma_u) + self.gamma_c

    def substeps(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """States after every substep, shape ``(n_sub, ..., n)``."""
        u = np.asarray(u, dtype=np.float64)
        xs = np.einsum("kij,...j->k...i", self.Phi_sub, x)
        us = u[None, ..., None] * self.gamma_u_sub.reshape((self.n_sub,) + (1,) * u.ndim + (-1,))
        return xs + us + self.gamma_c_sub.reshape((self.n_sub,) + (1,) * u.ndim + (-1,))


def rk4_affine_map(A: np.ndarray, b: np.ndarray, f: np.ndarray, h: float, n_sub: int) -> AffineStep:
    """RK4 over ``n_sub`` substeps of ``h`` for ``x' = A x + b u + f`` with ``u`` held, as one affine map."""
    if not (np.isfinite(h) and h > 0):
        raise ValueError(f"substep h must be positive and finite, got {h!r}")
    if int(n_sub) != n_sub or n_sub < 1:
        raise ValueError(f"n_sub must be a positive integer, got {n_sub!r}")
    n = A.shape[0]
    I = np.eye(n)
    Z = h * A
    Z2 = Z @ Z
    Z3 = Z2 @ Z
    P = I + Z + Z2 / 2.0 + Z3 / 6.0 + Z3 @ Z / 24.0  # RK4's stability polynomial P(hA)
    Qh = h * (I + Z / 2.0 + Z2 / 6.0 + Z3 / 24.0)  # h Q(hA): the response to a constant forcing
    # augmented single substep on (x, u, 1): [[P, Qh b, Qh f], [0, 1, 0], [0, 0, 1]]
    S = np.zeros((n + 2, n + 2))
    S[:n, :n] = P
    S[:n, n] = Qh @ b
    S[:n, n + 1] = Qh @ f
    S[n, n] = S[n + 1, n + 1] = 1.0
    subs = np.empty((n_sub, n + 2, n + 2))
    acc = np.eye(n + 2)
    for k in range(n_sub):
        acc = S @ acc
        subs[k] = acc
    return AffineStep(
        Phi=subs[-1, :n, :n].copy(),
        gamma_u=subs[-1, :n, n].copy(),
        gamma_c=subs[-1, :n, n + 1].copy(),
        Phi_sub=subs[:, :n, :n].copy(),
        gamma_u_sub=subs[:, :n, n].copy(),
        gamma_c_sub=subs[:, :n, n + 1].copy(),
        h=float(h),
        n_sub=int(n_sub),
    )
