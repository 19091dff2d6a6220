"""The observation, written once for both shells (:mod:`crane_env.core.kernels`), and its inverse.

The table of the shared entries is :data:`~crane_env.core.layout.OBS_ENTRIES` (the module docstring
of :mod:`crane_env.core.layout`); a task appends its own (:attr:`~crane_env.tasks.base.Task.extra_obs`).
:func:`observe` evaluates it (compiled: :func:`crane_env.core.kernels.observe_into`) on one env's
outputs or on rows of ``N`` envs; :func:`observation` on
outputs of any batch shape; :func:`state_from_observation` rebuilds the plant state from it.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ..params import CraneParams
from ..tasks import START, Task
from . import kernels
from .layout import (
    N_LINEAR,
    N_OUT,
    NU_RATE_SCALE,
    NU_SCALE,
    OBS_DIM,
    OBS_ENTRIES,
    OBS_HIGH,
    SWAY_LIMIT,
    obs_dim,
    output_rows,
)
from .program import MAX_OBS, fields, new_program

_HI = tuple(OBS_HIGH[:N_LINEAR].tolist())


@dataclass(frozen=True)
class ObservationSpec:
    """A task's observation as a table: per entry, the output row it reads, its bound and whether it is
    a ``tanh`` zoom (else clipped to ``[-bound, bound]``): the shared entries of
    :data:`~crane_env.core.layout.OBS_ENTRIES` (rows 0-7 clipped, rows 8-10 zooms), then the task's
    :attr:`~crane_env.tasks.base.Task.extra_obs` (its extra output rows from
    :data:`~crane_env.core.layout.N_OUT` on).

    Attributes:
        rows: the output row of each entry.
        bounds: each entry's bound (1 for a zoom).
        zoom: whether each entry is ``tanh`` of its row.
        n_rows: the output rows the sensors read (the shared ones, then the task's observed extra ones).
    """

    rows: tuple[int, ...]
    bounds: tuple[float, ...]
    zoom: tuple[bool, ...]
    n_rows: int

    @classmethod
    def of(cls, task: Task) -> ObservationSpec:
        extra = [N_OUT + (i if e.row is None else e.row) for i, e in enumerate(task.extra_obs)]
        rows = list(range(OBS_DIM)) + extra
        bounds = list(_HI) + [1.0] * (OBS_DIM - N_LINEAR) + [float(e.bound) for e in task.extra_obs]
        zoom = [False] * N_LINEAR + [True] * (OBS_DIM - N_LINEAR) + [e.zoom for e in task.extra_obs]
        n_rows = max([N_OUT + len(task.extra_obs), *(r + 1 for r in extra)])
        return cls(tuple(rows), tuple(bounds), tuple(zoom), n_rows)

    @property
    def dim(self) -> int:
        return len(self.rows)

    def fill(self, p: np.ndarray) -> None:
        """Write the table into the step program ``p`` (:data:`~crane_env.core.program.PROGRAM`)."""
        if self.dim > MAX_OBS:
            raise ValueError(f"an observation of {self.dim} entries: more than {MAX_OBS}")
        n, runs = self.dim, self.runs()
        p["n_obs"], p["n_runs"] = n, len(runs)
        p["obs_bound"][0, :n] = self.bounds
        p["obs_runs"][0, : len(runs)] = runs

    def runs(self) -> list[tuple[int, int, int, bool]]:
        """The entries as runs ``(first, end, first row, zoom)`` of one kind that read consecutive rows."""
        runs: list[list[int]] = []
        for i, (row, zoom) in enumerate(zip(self.rows, self.zoom, strict=True)):
            if runs and runs[-1][3] == zoom and runs[-1][2] + (i - runs[-1][0]) == row:
                runs[-1][1] = i + 1
            else:
                runs.append([i, i + 1, row, zoom])
        return [tuple(r) for r in runs]

    @cached_property
    def program(self) -> np.ndarray:
        """A step program holding the table alone (:func:`observe`'s; do not write to it)."""
        p = new_program()
        self.fill(p)
        return p

    @cached_property
    def fields(self) -> dict:
        """:attr:`program`'s fields as a dict (how the definitions read it on rows)."""
        return fields(self.program)


def observe(y: Any, spec: ObservationSpec) -> np.ndarray:
    """The observation (float32) of the outputs ``y`` as the table ``spec`` says (one env: ``(obs_dim,)``
    from its outputs; ``N`` envs: ``(N, obs_dim)``, F-ordered, from rows ``(k, N)``): each entry its row
    clipped to its bound, or ``tanh`` of its row, rounded to float32
    (:func:`crane_env.core.kernels.observe_into`: compiled for one env, its ``tanh`` in float64; on
    rows, its ``tanh`` in float32: to a rounding the same)."""
    R = np.asarray(y, dtype=np.float64)
    if R.ndim == 1:
        out = np.empty(spec.dim, np.float32)
        kernels.observe_env(R, spec.program, out)
        return out
    O = np.empty((spec.dim, R.shape[1]), np.float32)
    kernels.observe_into(R, spec.fields, O)
    return O.T


def check_observable(f: list[float], what: str) -> None:
    """Refuse outputs ``f`` (one env's, a list of floats) whose observation would be clipped (entries
    0-7 past their bounds: the state is no longer recoverable from it) or whose rope angle is past
    the sway limit (the episode would end at once): ``ValueError`` naming ``what`` and the entry."""
    for (name, bound), v in zip(OBS_ENTRIES[:N_LINEAR], f[:N_LINEAR], strict=True):
        if not -bound <= v <= bound:
            raise ValueError(f"{what}: its {name} would be {v:.4g}, past the observation's bound +-{bound:g}")
    for name, row in (("gripper rope", 4), ("payload rope", 5)):  # (rows O_NU1, O_NU in units of NU_SCALE)
        if abs(f[row] * NU_SCALE) > SWAY_LIMIT:
            raise ValueError(
                f"{what}: its {name} angle {f[row] * NU_SCALE:.4g} rad is past the sway limit "
                f"{SWAY_LIMIT} rad"
            )


def observation(y: np.ndarray, task: Task = START) -> np.ndarray:
    """The observation ``(..., obs_dim(task))`` float32 from the outputs ``y`` ``(..., n_outputs(task))``
    of :func:`~crane_env.core.layout.outputs` (batched; :func:`observe` on their rows)."""
    y = np.asarray(y, dtype=np.float64)
    spec = ObservationSpec.of(task)
    obs = observe(output_rows(y[..., : spec.n_rows]), spec)
    return np.ascontiguousarray(obs).reshape((*y.shape[:-1], spec.dim))


def state_from_observation(
    obs: np.ndarray, params: CraneParams, target_speed: float | None = None, task: Task = START
) -> np.ndarray:
    """The (task-frame) plant state ``(..., 9)`` reconstructed from observations of ``task`` (batched).

    The absolute slewing angle is unobservable and fixed by ``beta = 0``, unless the task observes
    it (the move's remaining distance: ``beta`` from the target); everything else
    inverts the observation's linear entries exactly (up to float32 rounding): ``alpha - beta``
    from ``Mc`` (``Mc = c (alpha-beta) + b2 (alpha'-beta')``), ``beta - phi`` and ``phi - psi``
    from ``nu1``, ``nu`` (eq. 5), the rates from ``nu1'``, ``nu'``, ``beta'``, ``alpha'``, and ``M``.

    Args:
        obs: observations of :class:`~crane_env.env.SlewCraneEnv`.
        params: the parameters the observation was made with.
        target_speed: the env's target speed (``params.omega_star`` by default).
        task: the env's task.
    """
    o = np.asarray(obs, dtype=np.float64)
    n = obs_dim(task)
    if o.shape[-1:] != (n,):
        raise ValueError(f"obs must have shape (..., {n}), got {np.shape(obs)}")
    w = params.omega_star if target_speed is None else float(target_speed)
    f = task.final_speed
    beta_d = w * (f + o[..., 0])
    alpha_d = w * (f + o[..., 1])
    M = o[..., 2] * params.M_max
    Mc = o[..., 3] * params.M_max
    nu1, nu = o[..., 4] * NU_SCALE, o[..., 5] * NU_SCALE
    nu1_d, nu_d = o[..., 6] * NU_RATE_SCALE, o[..., 7] * NU_RATE_SCALE
    beta = task.beta_from_extra(o[..., OBS_DIM:], params) if task.extra_obs else np.zeros_like(beta_d)
    phi = beta - nu1 * params.l1 / params.rho  # eq. 5 inverted
    psi = phi - nu * params.l / params.rho
    phi_d = beta_d - nu1_d * params.l1 / params.rho
    psi_d = phi_d - nu_d * params.l / params.rho
    alpha = beta + (Mc - params.b2 * (alpha_d - beta_d)) / params.c  # Mc (spec §1) inverted
    return np.stack([alpha, beta, phi, psi, alpha_d, beta_d, phi_d, psi_d, M], axis=-1)
