"""The two ways the step's definitions are evaluated: one env on python floats, ``N`` envs on rows.

Each definition of the step (:mod:`crane_env.core.step`: observation, reward, termination, info) is
written once, against an *ops* namespace, and evaluated by both shells:

* :data:`SCALAR`: one env, the outputs as a list of python floats (``y[i]`` a float). A numpy call
  on a tiny array costs about a microsecond, a python float operation a few tens of nanoseconds
  (spec §5): the single env's step stays as fast as Gymnasium's own.
* :data:`ROWS`: ``N`` envs, the outputs as rows ``(k, N)`` (``y[i]`` one contiguous row of ``N``
  values, the layout the vector env keeps).

Only the elementwise operations differ; python's arithmetic and comparison operators, and ``&``
and ``|`` on the resulting flags, work on both. A definition sums into a value it made itself with
``+=`` (``*=``): in place on rows (no temporary row), a new float for one env, the same result.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np


class ScalarOps:
    """Python floats (one env)."""

    #: An info value: a numpy scalar (a float that has a ``dtype``: torchrl's info reader needs one).
    number = staticmethod(np.float64)
    flag = staticmethod({False: np.False_, True: np.True_}.__getitem__)  # (the two numpy bools)

    abs = staticmethod(abs)
    log1p = staticmethod(math.log1p)

    # (min and max of two floats as the builtins' results: ``b`` only if it is below, above ``a``; a
    # python function call costs a third of the builtin's, which parses its arguments as an iterable)
    @staticmethod
    def minimum(a: Any, b: Any) -> Any:
        return b if b < a else a

    @staticmethod
    def maximum(a: Any, b: Any) -> Any:
        return b if b > a else a

    @staticmethod
    def weighted_log1p(weights: tuple[float, ...], xs: list[Any]) -> float:
        """``sum(w log(1 + x))`` over the weights ``w`` and the values ``x >= 0`` (paired in order)."""
        total, i, log1p = 0.0, 0, math.log1p
        for x in xs:  # (an index, not zip's tuples: a third faster)
            total += weights[i] * log1p(x)
            i += 1
        return total

    @staticmethod
    def excess_log(z: float, scale: float, cap: float) -> float:
        """``min(log(1 + max(z - 1, 0)) scale, cap)``: the log of the excess over 1, scaled and capped."""
        m = z - 1.0
        if 0.0 > m:  # (max(m, 0.0), min(., cap) as the builtins': inline)
            m = 0.0
        v = math.log1p(m) * scale
        return cap if cap < v else v

    @staticmethod
    def excess(z: float, scale: float, cap: float) -> float:
        """``min(max(z - 1, 0) scale, cap)``: the excess over 1, scaled and capped."""
        m = z - 1.0
        if 0.0 > m:
            m = 0.0
        v = m * scale
        return cap if cap < v else v

    @staticmethod
    def largest_abs(rows: tuple[int, ...], y: list[float]) -> float:
        """The largest ``|y[i]|`` of the rows ``rows`` (at least one)."""
        level = abs(y[rows[0]])
        for i in rows[1:]:
            v = abs(y[i])
            if v > level:
                level = v
        return level

    @staticmethod
    def max_abs(y: list[float], a: int, b: int) -> float:
        """The largest ``|y[i]|`` of rows ``a..b-1``."""
        if b - a == 2:  # (a pair, as the sway check and the offsets read: no slice, no builtin max)
            u, v = abs(y[a]), abs(y[a + 1])
            return v if v > u else u
        return max(map(abs, y[a:b]))

    @staticmethod
    def norm(block: list[float]) -> float:
        """The Euclidean norm of a block of rows."""
        return math.hypot(*block)

    @staticmethod
    def observation(y: list[float], spec: Any, within: bool = False, array: Any = None) -> np.ndarray:
        """An :class:`~crane_env.core.observation.ObservationSpec`'s entries of one env's outputs
        (``within``: the clipped entries are known to be within their bounds; ``array``: ``y[:spec.dim]``
        as a float64 array, converted in one call then, if the entries are those rows)."""
        tanh = math.tanh
        if within and array is not None and spec.contiguous:
            o = array.astype(np.float32)
            for i in spec.zoomed:
                o[i] = tanh(y[i])
            return o
        v = y[: spec.dim] if spec.contiguous else [y[r] for r in spec.rows]
        if not within:
            for i, h in spec.clipped:
                x = v[i]
                if x > h:
                    v[i] = h
                elif x < -h:
                    v[i] = -h
        for i in spec.zoomed:
            v[i] = tanh(v[i])
        return np.array(v, dtype=np.float32)


def _same(x: Any) -> Any:
    return x


class RowsOps:
    """Rows of ``N`` values (``N`` envs)."""

    number = staticmethod(_same)  # (the rows are arrays already)
    flag = staticmethod(_same)

    abs = staticmethod(np.absolute)
    log1p = staticmethod(np.log1p)
    where = staticmethod(np.where)
    zeros = staticmethod(np.zeros)

    # (np.minimum and np.maximum of a row and a number broadcast it at twice the cost of a full row of it:
    # the number as a cached full row, the same results)
    def minimum(self, a: Any, b: Any) -> Any:
        return np.minimum(a, self._full(b, a) if type(b) is float else b)

    def maximum(self, a: Any, b: Any) -> Any:
        return np.maximum(a, self._full(b, a) if type(b) is float else b)

    def _full(self, value: float, like: Any) -> Any:
        """``value`` as a read-only row of ``like``'s length, if ``like`` is a float64 row (else itself)."""
        if type(like) is not np.ndarray or like.ndim != 1 or like.dtype.char != "d":
            return value
        key = (value, len(like))
        row = self._rows.get(key)
        if row is None:
            if len(self._rows) > 64:
                self._rows.clear()
            row = self._rows[key] = np.full(len(like), value)
            row.setflags(write=False)
        return row

    def weighted_log1p(self, weights: tuple[float, ...], xs: list[np.ndarray]) -> np.ndarray:
        """``sum(w log(1 + x))`` over the weights ``w`` and the rows ``x >= 0`` (paired in order), with
        one logarithm per group of weights that are 1-4 times the group's smallest: ``w1 log(1 + x1) +
        k w1 log(1 + x2) = w1 log((1 + x1) (1 + x2)^k)`` (a logarithm of ``N`` values costs as much as
        ten products; the grouping is made once per set of weights)."""
        groups = self._log_groups.get(weights)
        if groups is None:
            groups = self._log_groups[weights] = _log_groups(weights)
        total = None
        for base, factors in groups:
            prod = None
            for i, k in factors:
                f = xs[i] + 1.0
                if k > 1:
                    f = f**k
                prod = f if prod is None else np.multiply(prod, f, out=prod)
            term = base * np.log(prod)
            total = term if total is None else np.add(total, term, out=total)
        return total

    @staticmethod
    def max_abs(y: np.ndarray, a: int, b: int) -> np.ndarray:
        """The largest ``|y[i]|`` of rows ``a..b-1``, per env."""
        block = np.absolute(y[a:b])
        return np.maximum.reduce(block, axis=0) if b - a > 2 else np.maximum(block[0], block[1], out=block[0])

    def excess_log(self, z: np.ndarray, scale: float, cap: float) -> np.ndarray:
        """``min(log(1 + max(z - 1, 0)) scale, cap)`` per env (a new array, the steps in place)."""
        m = np.subtract(z, 1.0, out=np.empty_like(z))  # (an array, also of a 0-d z)
        np.maximum(m, self._full(0.0, m), out=m)
        np.log1p(m, out=m)
        np.multiply(m, scale, out=m)
        return np.minimum(m, self._full(cap, m), out=m)

    def excess(self, z: np.ndarray, scale: float, cap: float) -> np.ndarray:
        """``min(max(z - 1, 0) scale, cap)`` per env (a new array, the steps in place)."""
        m = np.subtract(z, 1.0, out=np.empty_like(z))  # (an array, also of a 0-d z)
        np.maximum(m, self._full(0.0, m), out=m)
        np.multiply(m, scale, out=m)
        return np.minimum(m, self._full(cap, m), out=m)

    @staticmethod
    def largest_abs(rows: tuple[int, ...], y: np.ndarray) -> np.ndarray:
        """The largest ``|y[i]|`` of the rows ``rows`` (at least one), per env (a new array)."""
        a, n = rows[0], len(rows)
        if n > 1 and rows == tuple(range(a, a + n)):  # (a block of rows: one absolute)
            block = np.absolute(y[a : a + n])
            return np.maximum.reduce(block, axis=0) if n > 2 else np.maximum(block[0], block[1], out=block[0])
        level = np.absolute(y[a])
        for i in rows[1:]:
            np.maximum(level, np.absolute(y[i]), out=level)
        return level

    def norm(self, block: np.ndarray) -> np.ndarray:
        """The Euclidean norm of a block of rows ``(k, N)``, per env (a sum of squares by BLAS)."""
        ones = self._ones.get(len(block))
        if ones is None:
            ones = self._ones[len(block)] = np.ones(len(block))
        return np.sqrt(ones @ np.square(block))

    def __init__(self) -> None:
        self._bounds: dict[tuple[Any, int, int, int], tuple[np.ndarray, np.ndarray]] = {}
        self._log_groups: dict[tuple[float, ...], tuple[tuple[float, tuple[tuple[int, int], ...]], ...]] = {}
        self._ones: dict[int, np.ndarray] = {}
        self._rows: dict[tuple[float, int], np.ndarray] = {}

    def observation(self, y: np.ndarray, spec: Any) -> np.ndarray:
        """An :class:`~crane_env.core.observation.ObservationSpec`'s entries of rows ``y`` ``(k, N)``:
        ``(N, obs_dim)`` float32, F-ordered (as Gymnasium's CartPole vector env returns them)."""
        n = y.shape[1]
        O = np.empty((spec.dim, n), np.float32)
        for first, row, count in spec.sources:
            np.copyto(O[first : first + count], y[row : row + count], casting="unsafe")
        for a, b, zoom in spec.runs:
            block = O[a:b]
            if zoom:  # (in float32: a quarter of float64's cost; the one-env evaluation rounds after)
                np.tanh(block, out=block)
            else:  # (full-size bounds: np.minimum is twice as fast without broadcasting)
                hi, lo = self._full_bounds(spec, a, b, n)
                np.minimum(block, hi, out=block)
                np.maximum(block, lo, out=block)
        return O.T

    def _full_bounds(self, spec: Any, a: int, b: int, n: int) -> tuple[np.ndarray, np.ndarray]:
        key = (spec.bounds, a, b, n)
        if key not in self._bounds:
            if len(self._bounds) > 64:
                self._bounds.clear()
            hi = np.repeat(np.array(spec.bounds[a:b], np.float32)[:, None], n, axis=1)
            self._bounds[key] = (hi, -hi)
        return self._bounds[key]


def _log_groups(weights: tuple[float, ...]) -> tuple[tuple[float, tuple[tuple[int, int], ...]], ...]:
    """The terms (their indices) grouped by a base weight and each term's power of it (1-4)."""
    groups: dict[float, list[tuple[int, int]]] = {}
    for i in sorted(range(len(weights)), key=lambda j: weights[j]):
        w = weights[i]
        base = next((b for b in groups if w / b in (1.0, 2.0, 3.0, 4.0) and (w / b) * b == w), w)
        groups.setdefault(base, []).append((i, round(w / base)))
    return tuple((base, tuple(f)) for base, f in groups.items())


def _bound(ops: Any) -> Any:
    """``ops`` with its operations in its own ``__dict__`` (an attribute found there costs half a class's
    static method: the step calls a dozen of them)."""
    for name in dir(type(ops)):
        if not name.startswith("_"):
            setattr(ops, name, getattr(ops, name))
    return ops


SCALAR = _bound(ScalarOps())
ROWS = _bound(RowsOps())
