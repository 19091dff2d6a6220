"""The classical baselines, all under the same torque limit, target speed and yardsticks (SPEC §3-4).

==========  ==========================================================================
name        controller
==========  ==========================================================================
direct      the paper's direct-on-line start (induction-motor model), :class:`DirectStart`;
            the direct stop and the direct move (SPEC §8), :class:`DirectStop`, :class:`DirectMove`
ramp        tuned open-loop torque S-curves (the paper's smooth start; the braking S-curve; the move's
            S-curve, cruise and braking S-curve timed for the rigid travel), :class:`Ramp`
zv/zvd/ei   input-shaped speed reference (the task's ramp or the move's trapezoid) + motor-speed PI,
            :class:`ShapedSpeedController`
lqr         full-state LQR with anti-windup integral action (start, stop); LQR tracking of the ramp's
            move with the angle error (move), :class:`LQRController`
optimal     the LP's time-optimal zero-residual plan of the task (the physical limit), :class:`OptimalPlan`
tracking    the task's LP plan (under swing/load limits) with LQR feedback around it, :class:`TrackingPlan`
robust      ``tracking`` with a plan that stands the unmeasured stiffness (+-20 %), :class:`RobustTracking`
adaptive    identifies the plant while it moves, re-plans and tracks (start, stop; SPEC §9), :class:`AdaptiveTracking`
==========  ==========================================================================

Each is built for *design* parameters (nominal by default) and a task (``task=``, the start-up by
default; ``theta=`` the move's target angle [rad]) and may be evaluated on another plant. A
controller class lists the tasks it supports (``tasks``); :func:`make_baselines` without names
builds every default baseline the task supports.

Each also takes the sensors it will see (``sensors=``: ``"ideal"``, the default, ``"realistic"``,
a :class:`~crane_env.sensors.SensorConfig` or a dict of its fields; SPEC §9). The open-loop ones
(``direct``, ``ramp``, ``optimal``) ignore them; the input-shaped ones read the motor speed off the
observation as it comes (:mod:`~agents.baselines.shapers`: the encoder noise hardly matters); the
full-state ones (``lqr``, ``tracking``) put a steady-state Kalman filter in front of their gain when
the sensors are not ideal (:mod:`~agents.baselines.observer`; ``observer=False`` reads the noisy
state as it is, ``process_noise=`` tunes the filter). With ideal sensors every baseline is as before.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from crane_env import CraneParams
from crane_env.tasks import Task, make_task

from ..base import Controller, ScheduleController
from .adaptive import AdaptiveTracking, fit_plant
from .direct import DirectMove, DirectStart, DirectStop, make_direct
from .lqr import LQRController, lqr_gain, tune_lqr
from .observer import KalmanObserver, ProcessNoise
from .optimal import LPPlan, OptimalPlan, lp_limit, lp_plan, lp_steps
from .ramp import Ramp, RampStart, s_curve_commands, tune_ramp
from .tracking import RobustTracking, TrackingPlan
from .shapers import ShapedSpeedController, convolve, ei_shaper, residual_vibration, zv_shaper, zvd_shaper

def _shaped(kind: str) -> Callable[..., Controller]:
    def make(params: CraneParams | None = None, **kwargs) -> Controller:
        return ShapedSpeedController(kind, params, **kwargs)

    make.controller_class = ShapedSpeedController  # type: ignore[attr-defined]
    return make


#: Baseline names in reporting order, with their factories ``(design params, **kwargs) -> controller``.
BASELINES: dict[str, Callable[..., Controller]] = {
    "direct": make_direct,
    "ramp": Ramp,
    "zv": _shaped("zv"),
    "zvd": _shaped("zvd"),
    "ei": _shaped("ei"),
    "lqr": LQRController,
    "optimal": OptimalPlan,
}
#: Baselines that are built on request (``make_baseline``) but not part of the default reports.
EXTRA_BASELINES: dict[str, Callable[..., Controller]] = {
    "tracking": TrackingPlan,
    "robust": RobustTracking,
    "adaptive": AdaptiveTracking,
}
#: Every baseline ``make_baseline`` builds: the default ones, then the extra ones.
ALL_BASELINES: dict[str, Callable[..., Controller]] = {**BASELINES, **EXTRA_BASELINES}


def make_baseline(name: str, params: CraneParams | None = None, **kwargs) -> Controller:
    """One baseline by name, designed for ``params`` (nominal by default); ``kwargs``: the
    controller's (``task``, ``theta``, ``sensors``, ...)."""
    if name not in ALL_BASELINES:
        raise ValueError(f"unknown controller {name!r}; choose from {', '.join(ALL_BASELINES)}")
    return ALL_BASELINES[name](params, **kwargs)


def design_kwargs(name: str, measured: bool) -> dict:
    """The extra design arguments of baseline ``name`` designed from ``measured`` parameters (an
    informed env's plant) or not: ``{"measured": True}`` for the baselines that use it (their
    ``takes_measured``; ``adaptive``'s fit stays within the measurement's errors), else none."""
    factory = ALL_BASELINES[name]
    cls = getattr(factory, "controller_class", factory)
    return {"measured": True} if measured and getattr(cls, "takes_measured", False) else {}


def supports(name: str, task: "Task | str | None" = None) -> bool:
    """Whether the baseline ``name`` has a design for ``task`` (the start-up by default)."""
    factory = ALL_BASELINES[name]
    task = make_task(task).name
    if factory is make_direct:
        return task in ("start", "stop", "move")
    cls = getattr(factory, "controller_class", factory)
    allowed = getattr(cls, "tasks", None)
    return allowed is None or task in allowed


def make_baselines(params: CraneParams | None = None, names: Iterable[str] | None = None, **kwargs) -> dict[str, Controller]:
    """The baselines ``names`` (by default every default one the task in ``kwargs`` supports),
    designed for ``params``, as ``{name: controller}``."""
    if names is None:
        names = [n for n in BASELINES if supports(n, kwargs.get("task"))]
    return {n: make_baseline(n, params, **kwargs) for n in names}


__all__ = [
    "ALL_BASELINES",
    "BASELINES",
    "EXTRA_BASELINES",
    "AdaptiveTracking",
    "design_kwargs",
    "Controller",
    "DirectMove",
    "DirectStart",
    "DirectStop",
    "KalmanObserver",
    "LPPlan",
    "LQRController",
    "OptimalPlan",
    "ProcessNoise",
    "RobustTracking",
    "Ramp",
    "RampStart",
    "ScheduleController",
    "ShapedSpeedController",
    "TrackingPlan",
    "convolve",
    "ei_shaper",
    "lp_limit",
    "lp_plan",
    "lp_steps",
    "lqr_gain",
    "make_baseline",
    "make_baselines",
    "supports",
    "residual_vibration",
    "s_curve_commands",
    "tune_lqr",
    "tune_ramp",
    "zv_shaper",
    "zvd_shaper",
]
