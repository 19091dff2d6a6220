"""The plant interface the shells step: batched ``step(x, u)`` (spec §3, §7).

A :class:`Plant` maps the states ``x`` ``(N, 9)`` (:mod:`crane_env.dynamics`' order, in the task
frame) and the clipped torque commands ``u`` ``(N,)`` [N m], each held over one control period, to
the next states, and reads the task's outputs of a state (:func:`~crane_env.core.layout.outputs`).
Today's one implementation is :class:`~crane_env.core.maps.TaskMaps`: eq. 16 with the torque drive
is linear, so RK4 over a period is one affine map, folded with the affine outputs into one matrix
that the shells multiply (:attr:`~crane_env.core.maps.TaskMaps.G`; the vector env in its own state
coordinates). A plant that changes while it runs (a hoisting rope: ``l(t)``) is another
implementation of the same two methods.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    """A plant stepped with its command held over one control period, batched over a leading axis."""

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The states ``(N, 9)`` one control period after ``x`` ``(N, 9)`` under the commands ``u``
        ``(N,)`` [N m]."""
        ...

    def outputs(self, x: np.ndarray) -> np.ndarray:
        """The task's outputs ``(N, n_outputs)`` of the states ``x`` ``(N, 9)``."""
        ...
