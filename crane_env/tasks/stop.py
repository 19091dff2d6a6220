"""Braking (SPEC §8): from steady slewing at ``omega*``, come to rest with nothing left swinging.

The task of ``SlewCraneStop-v0``, the paper's second mode. Start: steady slewing at the reference
speed ``w`` (``omega*`` by default): every rate ``w``, ``alpha - beta = M0/c``, ropes vertical,
``M = M0``. End: every rate zero, the transmission still pre-strained by ``M0`` (the drive, or the
brake, holds it), ropes vertical. Usable (SPEC §8): ``|beta'| <= 2 % w``, ``|d_g|``, ``|d_p| <= 5 cm``
to the end of the rollout. Reported besides: the stopping angle, how far the crane turned from the
start of braking to the end of the rollout [rad].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import dynamics as dyn
from ..params import CraneParams
from .base import Task, rigid_inertia


def steady_slewing(p: CraneParams, w: float) -> np.ndarray:
    """The plant state ``(9,)`` of steady slewing at ``w``: every rate ``w``, ``alpha - beta = M0/c``,
    ropes vertical, ``M = M0`` (an equilibrium of eq. 16 under the held ``M0``), at ``beta = 0``."""
    x = dyn.initial_state(p, "torque")
    x[dyn.QD] = w
    return x


@dataclass(frozen=True)
class StopTask(Task):
    """Braking: steady slewing at ``w`` to rest (SPEC §8)."""

    name: ClassVar[str] = "stop"
    env_id: ClassVar[str] = "SlewCraneStop-v0"
    env_class: ClassVar[str] = "SlewCraneStopEnv"
    reported_only: ClassVar[tuple[str, ...]] = ("energy", "stopping_angle")
    final_speed: ClassVar[float] = 0.0
    report_units: ClassVar[dict[str, str]] = {"stopping_angle": "rad"}

    def initial_state(self, p: CraneParams, w: float, theta: float = 0.0) -> np.ndarray:
        return steady_slewing(p, w)

    def report(self, rollout, p, w, theta):
        return {"stopping_angle": rollout.beta[-1] - rollout.beta[0]}

    def min_time(self, p, w, theta, torque):
        return rigid_inertia(p) * w / (torque + p.M0)  # braking, helped by M0
