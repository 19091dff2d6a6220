"""The anti-sway start-up (spec §4): from rest, reach ``omega*`` with nothing left swinging.

The task of ``SlewCrane-v0``. Start: rest, the transmission pre-strained by ``M0`` (eq. 17).
End: steady slewing at the reference speed ``w`` (``omega*`` by default), ropes vertical, no
oscillation in the transmission. Usable (spec §4): ``|beta' - w| <= 2 % w``, ``|d_g|``,
``|d_p| <= 5 cm`` to the end of the rollout. Reported besides: ``t95``, the first time
``beta' >= 0.95 w`` (spec §4: reported, not a yardstick to beat).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import dynamics as dyn
from .. import metrics
from ..params import CraneParams
from .base import Task, rigid_inertia


@dataclass(frozen=True)
class StartTask(Task):
    """The start-up: rest (eq. 17) to steady slewing at ``w`` (spec §4)."""

    name: ClassVar[str] = "start"
    env_id: ClassVar[str] = "SlewCrane-v0"
    reported_only: ClassVar[tuple[str, ...]] = ("t95",)
    final_speed: ClassVar[float] = 1.0
    report_units: ClassVar[dict[str, str]] = {"t95": "s"}
    report_first: ClassVar[bool] = True

    def initial_state(self, p: CraneParams, w: float, theta: float = 0.0) -> np.ndarray:
        return dyn.initial_state(p, "torque")  # eq. 17

    def report(self, rollout, p, w, theta):
        return {"t95": metrics.t95(rollout.t, rollout.beta_d, w)}

    def min_time(self, p, w, theta, torque):
        return rigid_inertia(p) * w / (torque - p.M0)  # accelerating against M0
