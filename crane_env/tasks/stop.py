"""Braking (spec §8): from steady slewing at ``omega*``, come to rest with nothing left swinging.

The task of ``SlewCraneStop-v0``, the paper's second mode. Start: steady slewing at the reference
speed ``w`` (``omega*`` by default): every rate ``w``, ``alpha - beta = M0/c``, ropes vertical,
``M = M0``. End: every rate zero, the transmission still pre-strained by ``M0`` (the drive, or the
brake, holds it), ropes vertical. Usable (spec §8): ``|beta'| <= 2 % w``, ``|d_g|``, ``|d_p| <= 5 cm``
to the end of the rollout. Reported besides: the stopping angle, how far the crane turned from the
start of braking to the end of the rollout [rad].

# The env card (``SlewCraneStop-v0``)

Brake a slewing jib crane to rest without leaving its double-pendulum load swinging.

## Description

The plant of ``SlewCrane-v0`` (eq. 16 with the torque-controlled drive, RK4 over each
control period) with the paper's second mode as the task (spec §8, :mod:`crane_env.tasks.stop`):
the crane slews steadily at ``w`` (``omega*`` = 0.0947 rad/s by default); bring it to rest as
fast as possible with the gripper and the payload hanging still and no oscillation left in
the transmission (which stays pre-strained by ``M0``: the drive, or the brake, holds it).

## Action Space

As ``SlewCrane-v0``: ``Box(-1, 1, (1,), float32)``, ``M_cmd = a * M_max`` held for ``dt``;
out-of-range actions are clipped, NaN/inf or wrongly shaped ones raise ``ValueError``.
Holding ``M0 / M_max`` (0.1355) keeps the crane slewing; braking is a negative command.

## Observation Space

``Box(-high, high, (11,), float32)``: ``SlewCrane-v0``'s eleven entries with the speed errors
measured from rest: ``speed_error = beta'/w`` (1 at the start, 0 at rest), ``motor_speed_error
= alpha'/w``, ``speed_zoom = tanh((beta'/w) / 0.02)``; the others as ``SlewCrane-v0``
(drive and elastic torque, rope angles and rates, offset zooms). No position entry: where the
crane stops is reported (``stopping_angle``), not a target.

## Rewards

``SlewCrane-v0``'s reward (:class:`~crane_env.core.reward.RewardConfig`, same default weights) with
the speed error from rest: ``z_s = beta'/(0.02 w)``, ``e = |beta'|/w``; the usable bonus
while ``|beta'| <= 2 % w`` and ``|d_g|, |d_p| <= 5 cm``. In ``[0, 1]`` per step.

## Starting State

Steady slewing at ``w``: every rate ``w``, ``alpha - beta = M0/c``, ropes vertical, ``M = M0``,
``beta = 0``. ``SlewCraneStopRandom-v0`` draws the plant at each reset as ``SlewCraneRandom-v0``.

## Episode End

Truncated after ``episode_seconds`` (20 s, 400 steps); terminated by the sway limit
(``|nu1|`` or ``|nu|`` > 0.5 rad) or a non-finite state, as ``SlewCrane-v0``.

## Info

As ``SlewCrane-v0``; at the episode's end ``info["yardsticks"]`` holds spec §8's yardsticks:
``time_to_usable`` (from rest: ``|beta'| <= 2 % w``, offsets within 5 cm to the end), the shared
ones and ``stopping_angle`` [rad], how far the crane turned (no ``t95``).

## Arguments

```python
import gymnasium as gym, crane_env
env = gym.make("SlewCraneStop-v0", render_mode="rgb_array")
envs = gym.make_vec("SlewCraneStop-v0", num_envs=1024, vectorization_mode="vector_entry_point")
```

Those of :class:`SlewCraneEnv`; ``target_speed`` is the speed the crane slews at when braking
starts. ``reset(options=...)`` as ``SlewCrane-v0``'s.

## Version History

* v0: initial version.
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
    """Braking: steady slewing at ``w`` to rest (spec §8)."""

    name: ClassVar[str] = "stop"
    env_id: ClassVar[str] = "SlewCraneStop-v0"
    reported_only: ClassVar[tuple[str, ...]] = ("energy", "stopping_angle")
    final_speed: ClassVar[float] = 0.0
    report_units: ClassVar[dict[str, str]] = {"stopping_angle": "rad"}

    def initial_state(self, p: CraneParams, w: float, theta: float = 0.0) -> np.ndarray:
        return steady_slewing(p, w)

    def report(self, rollout, p, w, theta):
        return {"stopping_angle": rollout.beta[-1] - rollout.beta[0]}

    def min_time(self, p, w, theta, torque):
        return rigid_inertia(p) * w / (torque + p.M0)  # braking, helped by M0
