"""The two ways the step's python-side definitions are evaluated: one env on python floats, ``N`` envs
on rows.

The step's per-env formulas (observation, reward, account, terminations) are compiled once for both
shells (:mod:`crane_env.core.kernels`). What stays in python, the step's info
(:func:`~crane_env.core.step.step_info`) and a task's signal rows
(:meth:`~crane_env.tasks.base.Task.signal_rows`), is written once against an *ops* namespace:

* :data:`SCALAR`: one env, the outputs as python floats or numpy scalars (``y[i]`` one value);
* :data:`ROWS`: ``N`` envs, the outputs as rows ``(k, N)`` (``y[i]`` one row of ``N`` values).

Python's arithmetic and comparison operators work on both; only the conversion of an info value
differs.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class ScalarOps:
    """One env."""

    #: An info value: a numpy scalar (a float that has a ``dtype``: torchrl's info reader needs one).
    number = staticmethod(np.float64)
    flag = staticmethod({False: np.False_, True: np.True_}.__getitem__)  # (the two numpy bools)


def _same(x: Any) -> Any:
    return x


class RowsOps:
    """Rows of ``N`` values (``N`` envs)."""

    number = staticmethod(_same)  # (the rows are arrays already)
    flag = staticmethod(_same)


SCALAR = ScalarOps()
ROWS = RowsOps()
