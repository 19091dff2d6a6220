"""The types of an LP plan (:mod:`crane_env.limit`, spec §4 / §8): its limits besides the terminal state,
:class:`PlanLimits`, and the plan itself, :class:`LPPlan`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PlanLimits:
    """Limits of a plan besides the terminal state, held at every control step (``None``: none).

    Attributes:
        command: ``|M_cmd| <= command * M_max`` (1: the drive's limit).
        command_range: ``(low, high)``: ``low <= M_cmd / M_max <= high`` as well (within
            ``[-command, command]``; ``None``: no more than ``command``). A one-signed plan, e.g.
            ``(0, 1)``: a start-up that never brakes, ``(-1, M0 / M_max)``: a stop that never drives
            forward beyond the resisting torque (``bench/bench_one_signed.py``). The plan's commands
            only: a tracking controller's feedback is bounded by ``command``.
        offset: ``|d_p| <= offset`` [m], the payload's swing (spec §1).
        elastic: ``|Mc| <= elastic`` [N m], the transmission's load.
        reach: ``beta' >= 0.95 omega*`` from this time on [s] (the ``t95`` of spec §4, kept).
        touch: ``beta' >= 0.95 omega*`` at this time [s], so ``t95 <= touch`` (spec §4's "first
            time"); the speed may fall again afterwards unless ``floor`` holds it.
        floor: ``beta' >= floor * omega*`` at every step from ``touch`` on (a fraction of
            ``omega*`` in (0, 1]; needs ``touch``): how far the speed may fall after touching.
        duration: the plan's length [s] instead of the shortest (rounded up to whole control
            periods): the smoothest plan of that length (least total variation of the command,
            the objective every plan minimises at its length), e.g. for a torque-rate budget.
        stiffness: a relative spread ``s`` of the transmission's stiffness ``c`` the plan must
            stand (spec §9: ``c`` is not measured): on the plants with ``c (1 + f s)``,
            ``f`` in :data:`STIFFNESS_POINTS`, the plan's terminal state lies within
            ``stiffness_band`` of the task's terminal state, in units of the usable band's tolerances
            (the zero-residual terminal state still holds on the design plant). A multi-model plan:
            a little longer than the design plant's limit, far less residual off it.
        stiffness_band: that bound (a fraction of the tolerances; 0.5 by default).
        free_ends: the commands are free only in the plan's first and last ``free_ends`` seconds;
            in between the drive holds ``M0`` (the move's cruise at the speed limit, where the
            time-optimal plan holds it too). A move's plan is then taken from a table per plant of
            the farthest target each plan length reaches (:func:`~crane_env.limit.lp._farthest`, LPs of
            at most ``2 free_ends / dt`` commands, cached), as the mixture of two of its plans: a plan per
            target angle in 1-2 ms once the table is filled (with 12 s on the nominal plant: 181 s for every
            length of the 15-180 degree moves on this 2-core machine, where the plain LP takes 1.3 s at 90 and
            8.8 s at 180 degrees per target; ``bench/bench_move_plans.py``). The plan is at least as long as
            the LP limit, and longer where the load's sway would have been cancelled during the cruise (there:
            1.003x at 75 and 1.008x at 180 degrees; 30, 45, 60, 90 and 120 degrees exact). A plan of at most
            ``2 free_ends`` is the plain LP's length. The table's plans trade a little reach for a smooth
            command (:data:`~crane_env.limit.lp.REACH_SMOOTHING`).
    """

    command: float = 1.0
    offset: float | None = None
    elastic: float | None = None
    reach: float | None = None
    touch: float | None = None
    floor: float | None = None
    duration: float | None = None
    stiffness: float | None = None
    stiffness_band: float = 0.5
    free_ends: float | None = None
    command_range: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if isinstance(self.command, bool) or not (
            isinstance(self.command, (int, float)) and 0.0 < self.command <= 1.0
        ):
            raise ValueError(f"PlanLimits.command must be in (0, 1], got {self.command!r}")
        if self.command_range is not None:
            r = self.command_range
            ok = (
                isinstance(r, (tuple, list))
                and len(r) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in r)
                and -1.0 <= r[0] < r[1] <= 1.0
            )
            if not ok:
                raise ValueError(
                    f"PlanLimits.command_range must be (low, high) with -1 <= low < high <= 1, got {r!r}"
                )
            object.__setattr__(self, "command_range", (float(r[0]), float(r[1])))  # (hashable)
            low, high = self.command_bounds()
            if low >= high:
                raise ValueError(
                    f"PlanLimits.command_range {r!r} leaves no command within |M_cmd| <= {self.command} M_max"
                )
        for name in (
            "offset",
            "elastic",
            "reach",
            "touch",
            "floor",
            "duration",
            "stiffness",
            "stiffness_band",
            "free_ends",
        ):
            v = getattr(self, name)
            if v is not None and (
                isinstance(v, bool) or not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0)
            ):
                raise ValueError(f"PlanLimits.{name} must be a positive number or None, got {v!r}")
        if self.stiffness is not None and self.stiffness >= 1.0:
            raise ValueError(
                f"PlanLimits.stiffness must be a relative spread in (0, 1), got {self.stiffness!r}"
            )
        if self.floor is not None and (self.touch is None or self.floor > 1.0):
            raise ValueError(
                f"PlanLimits.floor must be in (0, 1] and needs touch, got floor={self.floor!r}, "
                f"touch={self.touch!r}"
            )

    def command_bounds(self) -> tuple[float, float]:
        """The plan's commands' bounds ``(low, high)`` [units of ``M_max``], of ``command`` and
        ``command_range``."""
        if self.command_range is None:
            return -self.command, self.command
        low, high = self.command_range
        return max(low, -self.command), min(high, self.command)

    @classmethod
    def coerce(cls, value: PlanLimits | dict | None) -> PlanLimits:
        """A ``PlanLimits`` from itself, a dict of its fields, or ``None`` (no extra limits)."""
        if value is None:
            return NO_LIMITS
        if isinstance(value, cls):
            return value
        if isinstance(value, dict):
            unknown = sorted(set(value) - {f.name for f in dataclasses.fields(cls)})
            if unknown:
                raise ValueError(f"unknown PlanLimits field(s) {unknown}")
            return cls(**value)
        raise ValueError(f"limits must be a PlanLimits, a dict or None, got {value!r}")


NO_LIMITS = PlanLimits()
#: The stiffness factors ``f`` of :attr:`PlanLimits.stiffness`'s plants, ``c (1 + f s)``: the
#: spread's ends and midpoints (the terminal error is not linear in ``c``).
STIFFNESS_POINTS = (-1.0, -0.5, 0.5, 1.0)


@dataclass(frozen=True)
class LPPlan:
    """A time-optimal zero-residual plan.

    Attributes:
        commands: ``(K,)`` torque commands [N m], one per control period.
        seconds: ``K dt``, the LP limit [s] (``time_to_usable`` is a little shorter: the band is +-2 % /
            5 cm).
        steps: ``K``.
        terminal_error: max |z_K - z*| of the plan in tolerance units (numerically ~0).
    """

    commands: np.ndarray
    seconds: float
    steps: int
    terminal_error: float
