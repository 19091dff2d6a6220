"""The classical baselines, all under the same torque limit, target speed and yardsticks (SPEC §3-4).

==========  ==========================================================================
name        controller
==========  ==========================================================================
direct      the paper's direct-on-line start (induction-motor model), :class:`DirectStart`
ramp        a tuned open-loop torque S-curve (the paper's smooth start), :class:`RampStart`
zv/zvd/ei   input-shaped speed reference + motor-speed PI, :class:`ShapedSpeedController`
lqr         full-state LQR with anti-windup integral action, :class:`LQRController`
optimal     the LP's time-optimal zero-residual plan (the physical limit), :class:`OptimalPlan`
tracking    the LP plan (under swing/load limits) with LQR feedback around it, :class:`TrackingPlan`
==========  ==========================================================================

Each is built for *design* parameters (nominal by default) and may be evaluated on another plant.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from crane_env import CraneParams

from ..base import Controller, ScheduleController
from .direct import DirectStart
from .lqr import LQRController, lqr_gain, tune_lqr
from .optimal import LPPlan, OptimalPlan, lp_limit, lp_plan
from .ramp import RampStart, s_curve_commands, tune_ramp
from .tracking import TrackingPlan
from .shapers import ShapedSpeedController, convolve, ei_shaper, residual_vibration, zv_shaper, zvd_shaper

#: Baseline names in reporting order, with their factories ``(design params, **kwargs) -> controller``.
BASELINES: dict[str, Callable[..., Controller]] = {
    "direct": DirectStart,
    "ramp": RampStart,
    "zv": lambda params=None, **kw: ShapedSpeedController("zv", params, **kw),
    "zvd": lambda params=None, **kw: ShapedSpeedController("zvd", params, **kw),
    "ei": lambda params=None, **kw: ShapedSpeedController("ei", params, **kw),
    "lqr": LQRController,
    "optimal": OptimalPlan,
}
#: Baselines that are built on request (``make_baseline``) but not part of the default reports.
EXTRA_BASELINES: dict[str, Callable[..., Controller]] = {"tracking": TrackingPlan}
#: Every baseline ``make_baseline`` builds: the default ones, then the extra ones.
ALL_BASELINES: dict[str, Callable[..., Controller]] = {**BASELINES, **EXTRA_BASELINES}


def make_baseline(name: str, params: CraneParams | None = None, **kwargs) -> Controller:
    """One baseline by name, designed for ``params`` (nominal by default)."""
    if name not in ALL_BASELINES:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(ALL_BASELINES)}")
    return ALL_BASELINES[name](params, **kwargs)


def make_baselines(params: CraneParams | None = None, names: Iterable[str] | None = None, **kwargs) -> dict[str, Controller]:
    """The baselines ``names`` (all by default), designed for ``params``, as ``{name: controller}``."""
    return {n: make_baseline(n, params, **kwargs) for n in (BASELINES if names is None else names)}


__all__ = [
    "ALL_BASELINES",
    "BASELINES",
    "EXTRA_BASELINES",
    "Controller",
    "DirectStart",
    "LPPlan",
    "LQRController",
    "OptimalPlan",
    "RampStart",
    "ScheduleController",
    "ShapedSpeedController",
    "TrackingPlan",
    "convolve",
    "ei_shaper",
    "lp_limit",
    "lp_plan",
    "lqr_gain",
    "make_baseline",
    "make_baselines",
    "residual_vibration",
    "s_curve_commands",
    "tune_lqr",
    "tune_ramp",
    "zv_shaper",
    "zvd_shaper",
]
