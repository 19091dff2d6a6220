"""A smooth start: the ``ramp`` baseline (the paper's recommendation instead of the direct start).

An open-loop torque S-curve: the excess torque over the resisting torque ``M0`` rises along a
raised cosine, holds, and falls back along a raised cosine (a trapezoid with smooth edges),
then the drive holds ``M0``. Its area is the rigid-body momentum of the target motion,
``J_tot omega*`` (the total angular momentum obeys ``dH/dt = M - M0``, eq. 16), so the crane
ends at ``omega*`` on average whatever the shape. Duration ``T`` and edge fraction ``f`` are
tuned by a scan on the design plant for the best ``time_to_usable``: the sway left behind
depends on how much of the profile's spectrum falls on the two pendulum modes.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from crane_env import CONTROL_DT, CraneParams

from ..base import ScheduleController
from .linear import total_inertia
from .tuning import batch_closed_loop, score

#: The scan: durations [s] (from the shortest the torque limit allows) and edge fractions.
DURATION_STEP = 0.05
MAX_DURATION = 15.0
EDGE_FRACTIONS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5)


def s_curve_commands(p: CraneParams, duration: float, edge: float, omega: float | None = None, dt: float = CONTROL_DT) -> np.ndarray:
    """Torque commands ``(K,)`` [N m] per control period of the S-curve start.

    The excess torque ``A s(t)`` (``s`` rises over ``edge * duration`` as ``(1 - cos)/2``, holds
    at 1, falls symmetrically) is averaged over each period and scaled so that its sum is
    exactly ``J_tot omega / dt``.

    Raises:
        ValueError: if the profile would need more than ``M_max`` (``duration`` too short).
    """
    omega = p.omega_star if omega is None else float(omega)
    if not (0.0 < edge <= 0.5):
        raise ValueError(f"ramp edge fraction must be in (0, 0.5], got {edge!r}")
    K = int(math.ceil(duration / dt - 1e-9))
    if K < 1:
        raise ValueError(f"ramp duration must be at least one control period, got {duration!r}")
    # period averages of s(t) on a fine grid
    fine = 20
    t = (np.arange(K * fine) + 0.5) * (dt / fine)
    te = edge * duration
    s = np.clip(np.minimum(t, duration - t) / te, 0.0, 1.0)
    s = 0.5 * (1.0 - np.cos(np.pi * s))
    s = s.reshape(K, fine).mean(axis=1)
    excess = s * (total_inertia(p) * omega / dt / s.sum())
    if excess.max() > p.M_max - p.M0 + 1e-6:
        raise ValueError(f"ramp duration {duration} s is too short for the torque limit M_max={p.M_max}")
    return p.M0 + excess


def shortest_duration(p: CraneParams, edge: float, omega: float | None = None) -> float:
    """The shortest S-curve the torque limit allows: area ``A (1 - f) T = J_tot omega``, ``A <= M_max - M0``."""
    omega = p.omega_star if omega is None else float(omega)
    return total_inertia(p) * omega / ((p.M_max - p.M0) * (1.0 - edge))


@lru_cache(maxsize=32)
def tune_ramp(p: CraneParams, omega: float | None = None, dt: float = CONTROL_DT) -> tuple[float, float, float]:
    """Scan duration and edge fraction on the design plant ``p``; returns ``(duration, edge, time_to_usable)``."""
    omega = p.omega_star if omega is None else float(omega)
    designs = []
    for f in EDGE_FRACTIONS:
        t0 = math.ceil(shortest_duration(p, f, omega) / DURATION_STEP + 1e-6) * DURATION_STEP
        designs += [(T, f) for T in np.arange(t0, MAX_DURATION + 1e-9, DURATION_STEP)]
    best = (math.inf, 0.0, 0.0)
    for chunk in range(0, len(designs), 400):
        part = designs[chunk : chunk + 400]
        cmds = [s_curve_commands(p, T, f, omega, dt) for T, f in part]
        U = np.full((len(part), max(c.size for c in cmds) + 1), p.M0)
        for i, c in enumerate(cmds):
            U[i, : c.size] = c

        def law(k, x, mem, U=U):
            return U[:, min(k, U.shape[1] - 1)], mem

        s = score(batch_closed_loop(p, law, len(part), dt=dt))
        i = int(np.argmin(s))
        if s[i] < best[0]:
            best = (float(s[i]), float(part[i][0]), float(part[i][1]))
    return round(best[1], 6), best[2], best[0]


class RampStart(ScheduleController):
    """The tuned torque S-curve start (open loop), then ``M0``.

    :param duration: S-curve duration [s]; with ``edge``, tuned by :func:`tune_ramp` when ``None``.
    :param edge: fraction of the duration spent on each raised-cosine edge.
    """

    name = "ramp"
    tasks = ("start",)

    def __init__(self, params: CraneParams | None = None, duration: float | None = None, edge: float | None = None, **kwargs):
        from crane_env import DEFAULT_PARAMS

        p = DEFAULT_PARAMS if params is None else params
        omega = kwargs.get("target_speed")
        dt = kwargs.get("dt", CONTROL_DT)
        if duration is None or edge is None:
            T, f, _ = tune_ramp(p, omega, dt)
            duration = T if duration is None else duration
            edge = f if edge is None else edge
        self.ramp_duration, self.edge = float(duration), float(edge)
        super().__init__(s_curve_commands(p, self.ramp_duration, self.edge, omega, dt), p, **kwargs)

    def describe(self):
        return {"name": self.name, "duration": self.ramp_duration, "edge": self.edge, "target_speed": self.target_speed}
