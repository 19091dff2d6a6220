"""A control step and a task's outputs folded into one matrix (spec §3, §5): :class:`TaskMaps`.

RK4's affine map over a control step (:func:`~crane_env.simulate.torque_drive_plant`) followed by
the affine outputs of :mod:`crane_env.core.layout`: one matrix-vector product yields the next
state and every output the observation, the reward and the info read.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import dynamics as dyn
from ..params import CraneParams
from ..simulate import TorqueDrivePlant, torque_drive_plant
from ..tasks import START, Task
from .layout import outputs


@dataclass(frozen=True)
class TaskMaps:
    """A control step and a task's outputs as one matrix, for given parameters (spec §3).

    With ``z = (x, M_cmd, 1)`` (11 entries), ``G @ z`` is ``(x_next, outputs(x_next))`` (``9 +
    n_outputs(task)`` entries, 32 for the start-up): RK4's affine map over ``n_sub`` substeps
    (:func:`~crane_env.simulate.torque_drive_plant`) followed by the affine :func:`outputs`.
    ``M_cmd`` must already be clipped to ``M_max``.

    Attributes:
        params, target_speed, task: what the maps were built for.
        plant: the cached :class:`~crane_env.simulate.TorqueDrivePlant` (its substeps, for recording).
        G: ``(9 + n_out, 11)`` the step map; ``H``, ``h0``: ``outputs(x) = H @ x + h0``.
        y0: the task's initial state (``theta = 0``: eq. 17 for the start-up, ``M = M0``) and its outputs.
    """

    params: CraneParams
    target_speed: float
    task: Task
    plant: TorqueDrivePlant
    G: np.ndarray
    H: np.ndarray
    h0: np.ndarray
    y0: np.ndarray

    def rows(self, x: np.ndarray) -> np.ndarray:
        """``(x, outputs(x))`` ``(32,)`` of a plant state ``x`` ``(9,)``: the layout of ``y0`` and of
        ``G``'s product."""
        return _state_rows(x, self.H, self.h0)

    # the plant interface (crane_env.core.plant.Plant), batched
    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The states ``(N, 9)`` one control period after ``x`` ``(N, 9)`` with ``M_cmd = u`` ``(N,)`` held
        (RK4's affine map, ``G``'s first 9 rows)."""
        x = np.asarray(x, dtype=np.float64)
        G = self.G[: dyn.N_TORQUE]
        return x @ G[:, : dyn.N_TORQUE].T + np.asarray(u, dtype=np.float64)[..., None] * G[:, -2] + G[:, -1]

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """The task's outputs ``(N, n_outputs)`` of the states ``x`` ``(N, 9)`` (``H x + h0``)."""
        return np.asarray(x, dtype=np.float64) @ self.H.T + self.h0


def record_map(maps: TaskMaps) -> np.ndarray:
    """``maps.G`` in the layout of the single env's recording: with a row's input ``z = (x, M_cmd, 1)``,
    ``record_map @ z`` is the next row ``(x_next, 0, 1, outputs(x_next))`` (``0``: the next command's
    place)."""
    G, n = maps.G, dyn.N_TORQUE
    unit = np.zeros((2, n + 2))
    unit[1, n + 1] = 1.0
    R = np.ascontiguousarray(np.vstack([G[:n], unit, G[n:]]))
    R.setflags(write=False)
    return R


def _state_rows(x: np.ndarray, H: np.ndarray, h0: np.ndarray) -> np.ndarray:
    return np.concatenate([x, H @ x + h0])


def task_maps(p: CraneParams, target_speed: float, dt: float, n_sub: int, task: Task = START) -> TaskMaps:
    """Build (and cache) the :class:`TaskMaps` for parameters ``p`` and ``task`` (cached per task
    class: the maps do not depend on a task's options, e.g. the move's target).

    Raises:
        ValueError: if RK4 is unstable at substep ``dt/n_sub`` for these parameters (the
            spectral radius of the step exceeds 1): use more substeps; or if the parameters are so
            extreme (e.g. a length of 1e-200 m) that the model is not finite.
    """
    return _task_maps(p, float(target_speed), dt, n_sub, type(task))


@lru_cache(maxsize=512)
def _task_maps(p: CraneParams, target_speed: float, dt: float, n_sub: int, kind: type[Task]) -> TaskMaps:
    from scipy.linalg import LinAlgWarning

    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"), warnings.catch_warnings():
            warnings.simplefilter("error", LinAlgWarning)
            return _build_maps(p, target_speed, dt, n_sub, kind())
    except (FloatingPointError, ZeroDivisionError, np.linalg.LinAlgError, LinAlgWarning) as exc:
        raise ValueError(
            f"these CraneParams give no finite model ({type(exc).__name__}: {exc}): {p}"
        ) from None


def _build_maps(p: CraneParams, target_speed: float, dt: float, n_sub: int, task: Task) -> TaskMaps:
    plant = torque_drive_plant(p, dt, n_sub)
    radius = float(np.max(np.abs(np.linalg.eigvals(plant.affine.Phi))))
    aff = plant.affine
    n = dyn.N_TORQUE
    if not radius <= 1.0 + 1e-6:  # (the rigid-body mode is a Jordan block at 1: eigvals jitter by ~1e-8)
        raise ValueError(
            f"n_substeps={n_sub}: RK4 at h={dt / n_sub:g} s is unstable for these parameters "
            f"(spectral radius {radius:.6g} > 1); increase n_substeps"
        )
    # outputs() is affine: read H and h0 off it by probing (one source of truth)
    probes = np.vstack([np.zeros((1, n)), np.eye(n)])
    out = outputs(probes, p, target_speed, task)
    h0 = out[0]
    H = (out[1:] - h0).T
    step = np.column_stack([aff.Phi, aff.gamma_u, aff.gamma_c])  # x_next = step @ (x, u, 1)
    out_map = H @ step
    out_map[:, -1] += h0
    G = np.ascontiguousarray(np.vstack([step, out_map]))
    y0 = _state_rows(task.initial_state(p, target_speed), H, h0)
    for a in (G, H, h0, y0):
        a.setflags(write=False)
    return TaskMaps(p, float(target_speed), task, plant, G, H, h0, y0)
