"""The vector env's coordinates: the plant in rows of ``N`` envs, stepped by one matrix product.

The vector env (:class:`~crane_env.vector_env.SlewCraneVectorEnv`) keeps its state in observation
coordinates ``s = (beta, outputs 0-7)`` (an affine change of basis of the plant state ``x``: the
outputs 0-7 determine everything but the absolute slew angle ``beta``), so that one product of the
step map (:func:`step_map`, :class:`~crane_env.core.maps.TaskMaps`' map in these coordinates) with
the inputs ``Z = (M_cmd / M_max, 1, s)`` of all envs yields their next states and every output at
once: the folded affine plant (:mod:`crane_env.core.plant`) in the layout of the rows backend
(:data:`~crane_env.core.ops.ROWS`). Everything is kept in rows (one contiguous row of ``N`` values per
quantity), in two buffers that a step reads and writes in turn.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .. import dynamics as dyn
from .. import metrics
from ..simulate import Rollout
from .layout import N_LINEAR, N_OSC, N_OUT, O_OSC
from .maps import TaskMaps

_N = dyn.N_TORQUE
_BETA = dyn.Q.start + 1  # the slew angle's index in the plant state
#: Rows of a step buffer: the command ``M_cmd / M_max``, 1, ``beta``, the outputs (24). The state
#: ``s = (beta, outputs 0-7)`` is rows 2-10 (``_X`` to ``_X + _S``); rows 0-10 are the step's
#: input ``z``; the map writes rows 2-25 (``beta``, outputs) of the other buffer.
_U, _BIAS, _X, _Y = 0, 1, 2, 3
_S = 1 + N_LINEAR  # the state's rows
_Z = _X + _S  # the input's rows
assert _S == _N  # (s is a change of basis of x)


def map_rows(n_out: int) -> list[int]:
    """The rows of TaskMaps.G (and y0) that the step map keeps: beta (x_next's), the ``n_out`` outputs."""
    return [_BETA, *range(_N, _N + n_out)]


#: OpenBLAS (here) multiplies ``(m x 11) @ (11 x N)`` about 4 times slower per row above 20 rows,
#: and uses threads above ``m N 11 > 4 * 65536`` (on a busy machine, 50 times slower): the shared
#: product is done in blocks of at most 20 rows and column chunks below that threshold.
_BLOCK_ROWS = 20
_BLAS_SINGLE_THREAD = 4 * 65536
#: OpenBLAS threads a dot product above 10^4 entries: the finite checks sum squares in chunks.
_DOT_CHUNK = 10_000
#: The oscillation coordinates ``v`` (8 rows of the outputs) span 6 dimensions only (``dq`` has
#: ``beta - beta = 0``, the rates relative to the centre of momentum have a zero weighted sum):
#: the step map computes their norm from 6 orthonormal combinations ``U^T v`` (one SVD per map);
#: the buffer's two other oscillation rows are not computed (the reward sums the first 6).
_OSC_RANK = 6
_OSC = 1 + O_OSC  # the oscillation rows in a step map's rows (beta, outputs)


def state_map(maps: TaskMaps) -> np.ndarray:
    """``P`` ``(9, 10)``: the plant state ``x = P[:, :9] @ s + P[:, 9]`` of the vector env's state
    ``s = (beta, outputs 0-7)`` (``s = S x + s0`` with ``S`` invertible: the observation's linear
    entries determine the relative state, :func:`~crane_env.core.observation.state_from_observation`)."""
    S = np.zeros((_S, _N))
    S[0, _BETA] = 1.0
    S[1:] = maps.H[:N_LINEAR]
    Sinv = np.linalg.inv(S)
    shift = np.zeros(_N)
    shift[dyn.Q] = 1.0  # a rotation of the whole crane: the outputs do not change
    if not np.abs(Sinv[:, 0] - shift).max() <= 1e-9:
        raise RuntimeError(f"the outputs 0-7 depend on the absolute slew angle ({Sinv[:, 0]})")
    Sinv[:, 0] = shift
    return np.column_stack([Sinv, -Sinv[:, 1:] @ maps.h0[:N_LINEAR]])


def step_map(maps: TaskMaps) -> tuple[np.ndarray, np.ndarray]:
    """The step map ``G`` ``(24, 11)`` in the vector env's coordinates, and the state map ``P`` of
    :func:`state_map`.

    ``G @ (M_cmd / M_max, 1, s) = (beta_next, outputs(x_next))``: ``maps.G``'s rows of ``beta`` and
    the outputs, with ``x = P (s, 1)`` substituted, ``M_max`` folded into the command's column (the
    buffer holds the clipped action); its 8 oscillation rows ``v`` replaced by ``U^T v`` (6 rows, the
    same norm: ``U`` from the SVD of those rows) and 2 zero rows, which the step does not compute
    (:data:`_OSC_RANK`). The column of ``beta`` is exactly ``(1, 0, ...)`` in the rows of ``beta``
    and the shared outputs (the dynamics and those outputs do not depend on the absolute angle; a
    task's extra outputs may: the move's distance to its target)."""
    P = state_map(maps)
    rows = map_rows(maps.H.shape[0])
    A = maps.G[rows]  # columns (x, M_cmd, 1)
    G = np.empty((len(rows), _Z))
    G[:, _U] = A[:, _N] * maps.params.M_max
    G[:, _BIAS] = A[:, _N + 1] + A[:, :_N] @ P[:, _N]
    G[:, _X:] = A[:, :_N] @ P[:, :_N]
    col = G[: 1 + N_OUT, _X]
    if not (
        abs(col[0] - 1.0) <= 1e-9 and np.abs(col[1:]).max() <= 1e-9 * np.abs(G[1 : 1 + N_OUT, _X + 1 :]).max()
    ):
        raise RuntimeError(f"the step depends on the absolute slew angle ({col})")
    col[:] = 0.0
    col[0] = 1.0
    U, sv, _ = np.linalg.svd(G[_OSC : _OSC + N_OSC])
    if not sv[_OSC_RANK:].max() <= 1e-9 * sv[0]:  # (structural: 2 null directions for any parameters)
        raise RuntimeError(f"the oscillation coordinates have rank > {_OSC_RANK} (singular values {sv})")
    G[_OSC : _OSC + _OSC_RANK] = U[:, :_OSC_RANK].T @ G[_OSC : _OSC + N_OSC]  # same norm as v
    G[_OSC + _OSC_RANK : _OSC + N_OSC] = 0.0
    return G, P


def chunks(x: np.ndarray) -> list[np.ndarray]:
    """A 1-d array as views of at most :data:`_DOT_CHUNK` entries."""
    return [x[i : i + _DOT_CHUNK] for i in range(0, len(x), _DOT_CHUNK)]


def finite(chunks: list[np.ndarray]) -> bool:
    """Whether the sum of the squares of ``chunks`` is finite: ``False`` if an entry is NaN or inf
    (or the squares overflow, about 10^154: check the entries then)."""
    total = 0.0
    for x in chunks:
        total += np.dot(x, x)
    return math.isfinite(total)


def row_blocks(rows: list[int], max_gap: int = 3) -> list[tuple[int, int]]:
    """The buffer rows ``rows`` as ``[a, b)`` ranges of at most ``_BLOCK_ROWS`` rows (gaps of up to
    ``max_gap`` rows are computed rather than split, unless that needs one more block)."""

    def blocks_of(a: int, b: int) -> int:
        return -(-(b - a) // _BLOCK_ROWS)

    runs: list[list[int]] = []
    for i in sorted(set(rows)):
        if runs and i - runs[-1][1] <= max_gap and blocks_of(runs[-1][0], i + 1) == blocks_of(*runs[-1]):
            runs[-1][1] = i + 1
        else:
            runs.append([i, i + 1])
    blocks = []
    for a, b in runs:
        k = -(-(b - a) // _BLOCK_ROWS)  # as few, as even blocks as possible
        edges = [a + (b - a) * j // k for j in range(k + 1)]
        blocks += list(itertools.pairwise(edges))
    return blocks


#: Finished episodes' yardsticks are computed in chunks of this many envs (bounds the memory).
_YARDSTICK_CHUNK = 256


class EpisodeRing:
    """The vector env's recording: the states ``s`` of ``n`` envs over the last ``steps + 1`` control
    steps (a ring indexed by the env's global step counter), from which the finished episodes'
    rollouts and yardsticks are made (``episode_yardsticks=True``)."""

    def __init__(self, steps: int, n: int) -> None:
        self.data = np.zeros((steps + 1, _S, n))
        self.data.fill(0.0)  # (touched now, so that no page faults slow the first episode down)

    def write(self, t: int, s: np.ndarray, idx: np.ndarray | None = None) -> None:
        """Record the states ``s`` ``(9, n)`` (of envs ``idx``, else all) at global step ``t``."""
        row = self.data[t % len(self.data)]
        if idx is None:
            row[:] = s
        else:
            row[:, idx] = s

    def episode(self, start: int, k: int, i: int) -> np.ndarray:
        """The states ``(k + 1, 9)`` of env ``i``'s episode that started at global step ``start``."""
        return self.data[(start + np.arange(k + 1)) % len(self.data), :, i]

    @staticmethod
    def rollout(s: np.ndarray, P: np.ndarray, maps: TaskMaps, task, theta, dt: float) -> Rollout:
        """The :class:`~crane_env.simulate.Rollout` of states ``s`` ``(k + 1, ..., 9)`` (state map ``P``,
        :func:`state_map`; absolute angles of the targets ``theta``)."""
        t = np.arange(len(s)) * dt
        return Rollout.from_states(t, task.to_absolute(s @ P[:, :_S].T + P[:, _S], theta), maps.params)

    def shared_yardsticks(self, table, idx, steps, t_now, P, maps, task, theta, dt) -> None:
        """Fill ``table`` (name -> ``(n,)``) with the yardsticks of the finished envs ``idx`` that share
        one plant (``maps``): one batched computation per episode length."""
        lengths = steps[idx].astype(np.int64)
        for k in np.unique(lengths).tolist():
            sel = idx[lengths == k]
            rows = (t_now - k + np.arange(k + 1)) % len(self.data)
            for c in range(0, len(sel), _YARDSTICK_CHUNK):
                part = sel[c : c + _YARDSTICK_CHUNK]
                s = self.data[rows[:, None], :, part[None, :]]  # (k+1, n, 9)
                roll = self.rollout(s, P, maps, task, theta[part], dt)
                m = metrics.rollout_metrics(
                    roll, maps.params, maps.target_speed, task=task, theta=theta[part]
                )
                for name, v in m.items():
                    table[name][part] = v
