"""The point-to-point slew (spec §8): from rest, slew by ``theta`` and stop there with the load still.

The task of ``SlewCraneMove-v0``: a crane's work cycle. Start: rest (eq. 17). End: rest at
``beta = theta`` (every rate zero, ``alpha - beta = M0/c``, ropes vertical), never faster than the
reference speed ``w`` (``omega*``: ``beta' <= w`` at every control step). Usable (spec §8): the jib
head, the gripper and the payload within 5 cm of the target on the slewing circle
(``rho |beta - theta|``, ``rho |phi - theta|``, ``rho |psi - theta|``) and ``|beta'| <= 2 % w`` to the
end of the rollout. Reported besides: the peak crane speed ``max beta'``.

The state is kept in the task frame (angles from the target, :mod:`crane_env.tasks.base`), so the
observation's extra entries tell what is left to go without ``theta`` in any map.

# The env card (``SlewCraneMove-v0``)

Slew a jib crane by a target angle and stop there with its double-pendulum load still.

## Description

The plant of ``SlewCrane-v0`` with a crane's work cycle as the task (spec §8,
:mod:`crane_env.tasks.move`): from rest (eq. 17), slew by ``theta`` (drawn per episode in
15-180 degrees, or fixed) and stop over the target with the jib head, the gripper and the
payload within 5 cm of it on the slewing circle, as fast as possible and never faster than
the rated speed ``w`` (``omega*``: ``beta' <= w`` at every control step).

## Action Space

As ``SlewCrane-v0``: ``Box(-1, 1, (1,), float32)``, ``M_cmd = a * M_max`` held for ``dt``.

## Observation Space

``Box(-high, high, (13,), float32)``: ``SlewCrane-v0``'s eleven entries with the speed errors
measured from rest (``speed_error = beta'/w``, ``motor_speed_error = alpha'/w``, ``speed_zoom =
tanh((beta'/w)/0.02)``), then what is left to go:

| idx | name           | definition                         | bounds |
|-----|----------------|------------------------------------|--------|
| 11  | remaining      | ``rho (theta - beta) / 10 m``      | +-50   |
| 12  | remaining_zoom | ``tanh(rho (theta - beta) / 0.05 m)`` | +-1 |

The observation has no ``theta`` otherwise: the state is kept with its angles measured from
the target, so one policy serves every target angle.

## Rewards

In ``[0, 1]`` per step (:class:`~crane_env.core.reward.RewardConfig`; the move's default weights):
with ``z_j = rho (beta - theta)/0.05 m`` and ``L(z) = log(1 + |z|)/log(51)``::

    cost  = min(3, 0.5 L(z_j) + 1.0 |theta - beta|/pi + 1.0 L(z_o) + 0.5 z_o/20
                   + 0.2 |dM|/M_max + 1.0 max(beta'/w - 1, 0)/0.02)
    bonus = 1.0 [usable: |beta'| <= 2 % w, jib head, gripper, payload within 5 cm of the target]
    r     = (3 - cost + bonus) / 4

``z_o`` the oscillation left (as ``SlewCrane-v0``); the last cost term charges the speed
above the limit.

``SlewCraneMove-v1`` and its ``Random`` / ``Informed`` versions: the aligned reward of
``SlewCrane-v1`` (spec §11, :mod:`crane_env.core.account`: the return of a usable move is
``-time_to_usable``), its potential's progress term scaled by 2 instead of 100
(``MoveTask.aligned_reward``: ``T_r`` is half a turn's rigid time, 35 s, seventeen times the
start-up's).

## Starting State

Rest (eq. 17) at ``beta = 0``; the target ``theta`` drawn with ``np_random`` (uniformly in
``target_angle_range``), or fixed by ``target_angle`` or ``reset(options={"target_angle": deg})``.
``SlewCraneMoveRandom-v0`` draws the plant too (as ``SlewCraneRandom-v0``).

## Episode End

Truncated after ``episode_seconds`` (60 s, 1200 steps); terminated by the sway limit or a
non-finite state, as ``SlewCrane-v0``.

## Info

As ``SlewCrane-v0``; at the episode's end ``info["yardsticks"]`` holds spec §8's yardsticks:
``time_to_usable`` (jib head, gripper, payload within 5 cm of the target and ``|beta'| <= 2 % w``
to the end), the shared ones and ``peak_speed`` [rad/s] (no ``t95``).
``env.unwrapped.target_angle`` is the episode's target [rad]; ``.state`` and ``.rollout()``
give absolute angles.

## Arguments

```python
import gymnasium as gym, crane_env
env = gym.make("SlewCraneMove-v0", target_angle=90)          # every episode 90 degrees
env = gym.make("SlewCraneMove-v0", target_angle_range=(30, 120))
obs, info = env.reset(options={"target_angle": 45})           # this episode 45 degrees
```

Those of :class:`SlewCraneEnv`, and ``target_angle`` (degrees in (0, 360], ``None``: drawn),
``target_angle_range`` (degrees, (15, 180)), ``overspeed_trip`` (``None``; e.g. 0.02: the episode
ends, terminated, once ``beta' > 1.02 w``, as a drive's overspeed protection trips; for training).
``target_speed`` is the speed limit ``w``. Bad
angles raise ``ValueError``.

## Version History

* v1: the aligned reward (spec §11), its potential's progress term scaled by 2; trips past
  ``1.02 w`` (``overspeed_trip=0.02``).
* v0: initial version (deprecated: its reward ranks slow controllers above the limit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .. import dynamics as dyn
from ..metrics import OFFSET_TOL
from ..params import CraneParams
from .base import ObsEntry, Task, TaskRows, angle_value, rigid_inertia

#: Scale of the observed remaining arc length of the jib head [m].
REMAINING_SCALE = 10.0
#: Default range of the drawn target angle [degrees] (spec §8).
DEFAULT_ANGLE_RANGE = (15.0, 180.0)
#: The key of ``reset(options=...)`` (and the constructor argument) that fixes the target [degrees].
TARGET_ANGLE = "target_angle"
#: What a move task's horizon leaves after the direct move's arrival [s] (spec §8).
SETTLE = 20.0


def rigid_move_time(p: CraneParams, w: float, theta: float, torque: float | None = None) -> float:
    """The arrival time of a rigid crane [s] under full torque (``torque``, ``M_max`` by default) to
    ``w``, cruise and full braking (the direct move's idealisation: ``J_tot w/(M_max - M0)`` up,
    ``J_tot w/(M_max + M0)`` down); a lower bound of every move that keeps ``beta' <= w``."""
    J, torque = rigid_inertia(p), p.M_max if torque is None else torque
    up, down = J * w / (torque - p.M0), J * w / (torque + p.M0)
    cruise = max(theta - 0.5 * w * (up + down), 0.0) / w
    return up + cruise + down


@dataclass(frozen=True)
class MoveTask(Task):
    """The point-to-point slew by ``theta`` (spec §8).

    Args:
        target_angle: a fixed target [degrees] for every episode; ``None`` draws one per episode.
        target_angle_range: the range of the drawn target [degrees] (15-180).
        overspeed_trip: end the episode (terminated) when ``beta'`` exceeds ``(1 + overspeed_trip) w``
            (the drive's overspeed protection; e.g. 0.02 for training under the 2 % bar); ``None``: never.
    """

    target_angle: float | None = None
    target_angle_range: tuple[float, float] = DEFAULT_ANGLE_RANGE
    overspeed_trip: float | None = None

    name: ClassVar[str] = "move"
    env_id: ClassVar[str] = "SlewCraneMove-v0"
    #: The ``-v1`` moves trip past ``1.02 w`` (spec §11: a faster move is never usable).
    v1_kwargs: ClassVar[dict[str, Any]] = {"overspeed_trip": 0.02}
    reported_only: ClassVar[tuple[str, ...]] = ()
    #: The aligned reward's potential scale: ``T_r`` (half a turn's rigid time, 35 s nominal) times 2
    #: instead of the preset's 100, a progress term of at most 70 s beside the band and oscillation
    #: terms' (up to 100 s each and 250 s), where the start-up's is 210 s. With the preset's 3,500 s
    #: no PPO evaluation from scratch was usable in 12.5 M steps; with 2 every seed had evaluations
    #: usable on 2 of 3 angles (docs/experiments.md, "The move from scratch: the potential's depth").
    #: The undiscounted return of a usable move is ``-time_to_usable`` at any scale (it telescopes).
    aligned_reward: ClassVar[dict[str, float]] = {"potential": 2.0}
    reward_defaults: ClassVar[dict[str, float]] = {
        "w_speed_log": 0.0,
        "w_speed_lin": 0.0,
        "w_position_log": 0.5,
        "w_position_lin": 1.0,
        "w_overspeed": 1.0,
    }
    final_speed: ClassVar[float] = 0.0
    option_keys: ClassVar[tuple[str, ...]] = (TARGET_ANGLE,)
    target_position: ClassVar[bool] = True
    speed_limit: ClassVar[float | None] = 1.0
    episode_seconds: ClassVar[float] = 60.0
    extra_obs: ClassVar[tuple[ObsEntry, ...]] = (
        ObsEntry("remaining", 50.0, False, "rho (theta - beta) / 10 m"),
        ObsEntry("remaining_zoom", 1.0, True, "tanh(rho (theta - beta) / 0.05 m)"),
    )
    #: extra rows: remaining, the jib head's, gripper's and payload's distance to the target in band
    #: units, the remaining angle over half a turn
    rows: ClassVar[TaskRows] = TaskRows(position_log=1, position_lin=4, bands=(1, 2, 3), offsets_usable=False)
    report_units: ClassVar[dict[str, str]] = {"peak_speed": "rad/s"}

    def __post_init__(self) -> None:
        if self.target_angle is not None:
            object.__setattr__(
                self, "target_angle", math.degrees(angle_value("target_angle", self.target_angle))
            )
        rng = self.target_angle_range
        try:
            lo, hi = (float(v) for v in rng)
        except (TypeError, ValueError):
            raise ValueError(f"target_angle_range must be (low, high) in degrees, got {rng!r}") from None
        for v in (lo, hi):
            angle_value("target_angle_range", v)
        if not lo <= hi:
            raise ValueError(f"target_angle_range must have low <= high, got {rng!r}")
        object.__setattr__(self, "target_angle_range", (lo, hi))
        trip = self.overspeed_trip
        if trip is not None:
            if (
                isinstance(trip, bool)
                or not isinstance(trip, (int, float))
                or not math.isfinite(trip)
                or trip < 0
            ):
                raise ValueError(
                    f"overspeed_trip must be a number >= 0 (a fraction of w) or None, got {trip!r}"
                )
            object.__setattr__(self, "overspeed_trip", float(trip))

    @property
    def draws_target(self) -> bool:
        return self.target_angle is None

    def trip_level(self) -> float | None:
        return None if self.overspeed_trip is None else 1.0 + self.overspeed_trip  # (row 0 is beta'/w)

    def episode_angle(self, options: Mapping[str, Any], rng: np.random.Generator) -> float:
        if options.get(TARGET_ANGLE) is not None:
            return angle_value(f"options['{TARGET_ANGLE}']", options[TARGET_ANGLE])
        if self.target_angle is not None:
            return math.radians(self.target_angle)
        lo, hi = self.target_angle_range
        return math.radians(float(rng.uniform(lo, hi)))

    def initial_state(self, p: CraneParams, w: float, theta: float = 0.0) -> np.ndarray:
        return self.from_absolute(dyn.initial_state(p, "torque"), theta)  # eq. 17, angles from the target

    @property
    def n_extra(self) -> int:
        return 5

    def extra_outputs(self, x, p, w):
        q = np.asarray(x, dtype=np.float64)[..., dyn.Q]  # angles from the target
        to_go = -p.rho * q[..., 1:4]  # rho (theta - beta), rho (theta - phi), rho (theta - psi)
        return np.concatenate(
            [to_go[..., :1] / REMAINING_SCALE, to_go / OFFSET_TOL, -q[..., 1:2] / math.pi], axis=-1
        )

    def beta_from_extra(self, extra: np.ndarray, p: CraneParams) -> np.ndarray:
        """The task-frame slew angle from the observation's extra entries (the remaining arc length)."""
        return -np.asarray(extra, dtype=np.float64)[..., 0] * REMAINING_SCALE / p.rho

    def band(self, rollout, p, w, theta):
        r = rollout
        return r.beta_d, [p.rho * (r.beta - theta), p.rho * (r.phi - theta), p.rho * (r.psi - theta)]

    def report(self, rollout, p, w, theta):
        return {"peak_speed": rollout.beta_d.max(axis=0)}

    def min_time(self, p, w, theta, torque):
        return rigid_move_time(p, w, theta, torque)

    def horizon(self, p, w, theta):
        return max(40.0, 5.0 * math.ceil((rigid_move_time(p, w, theta) + SETTLE) / 5.0))


def move_task(
    task: Task | str | None = None,
    target_angle: float | None = None,
    target_angle_range: tuple[float, float] = DEFAULT_ANGLE_RANGE,
    overspeed_trip: float | None = None,
) -> Task | str:
    """The task of a move env's arguments: ``task`` as given, else a :class:`MoveTask` of the
    task arguments (``ValueError`` for both)."""
    if task is None:
        return MoveTask(target_angle, target_angle_range, overspeed_trip)
    if target_angle is not None or overspeed_trip is not None:
        raise ValueError("pass either task or target_angle/overspeed_trip, not both")
    return task
