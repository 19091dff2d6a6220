"""The classical baselines, all under the same torque limit, target speed and yardsticks (spec §3-4).

==========  ==========================================================================
name        controller
==========  ==========================================================================
direct      the paper's direct-on-line start (induction-motor model), :class:`DirectStart`;
            the direct stop and the direct move (spec §8), :class:`DirectStop`, :class:`DirectMove`
ramp        tuned open-loop torque S-curves (the paper's smooth start; the braking S-curve; the move's
            S-curve, cruise and braking S-curve timed for the rigid travel), :class:`Ramp`
zv/zvd/ei   input-shaped speed reference (the task's ramp or the move's trapezoid) + motor-speed PI,
            :class:`ShapedSpeedController`
lqr         full-state LQR with anti-windup integral action (start, stop); LQR tracking of the ramp's
            move with the angle error (move), :class:`LQRController`
optimal     the LP's time-optimal zero-residual plan of the task (the physical limit), :class:`OptimalPlan`
tracking    the task's LP plan (under swing/load limits) with LQR feedback around it, :class:`TrackingPlan`
robust      ``tracking`` with a plan that stands the unmeasured stiffness (+-20 %), :class:`RobustTracking`
adaptive    identifies the plant while it moves, re-plans and tracks (start, stop; spec §9),
            :class:`AdaptiveTracking`
replan      manual mode only: at each change of the operator's set-point the LP from the current
            state to the new steady state, tracked with LQR feedback, :class:`Replan`
==========  ==========================================================================

Manual mode (spec §10, :mod:`~agents.baselines.manual`) has its own designs of ``direct`` (the
set-point ramped at full torque through the motor-speed PI, :class:`SetPointSpeed`), ``zv``/``zvd``
(the same, input-shaped), ``lqr`` (the LQR around steady slewing at the set-point,
:class:`SetPointLQR`) and ``replan``: ``make_baseline(name, task="manual")`` builds them.

Each is built for *design* parameters (nominal by default) and a task (``task=``, the start-up by
default; ``theta=`` the move's target angle [rad]) and may be evaluated on another plant. A
controller class lists the tasks it supports (``tasks``); :func:`make_baselines` without names
builds every default baseline the task supports. The table of them all, with where each is
reported and what it may teach, is :mod:`~agents.baselines.registry`.

Each also takes the sensors it will see (``sensors=``: ``"ideal"``, the default, ``"realistic"``,
a :class:`~crane_env.sensors.SensorConfig` or a dict of its fields; spec §9). The open-loop ones
(``direct``, ``ramp``, ``optimal``) ignore them; the input-shaped ones read the motor speed off the
observation as it comes (:mod:`~agents.baselines.shapers`: the encoder noise hardly matters); the
full-state ones (``lqr``, ``tracking``) put a steady-state Kalman filter in front of their gain when
the sensors are not ideal (:mod:`~agents.baselines.observer`; ``observer=False`` reads the noisy
state as it is, ``process_noise=`` tunes the filter). With ideal sensors every baseline is as before.
"""

from __future__ import annotations

from ..base import Controller, ScheduleController
from .adaptive import AdaptiveTracking, fit_plant
from .direct import DirectMove, DirectStart, DirectStop, make_direct
from .lqr import LQRController, lqr_gain, tune_lqr
from .manual import RampedSetPoint, Replan, SetPointLQR, SetPointSpeed
from .observer import KalmanObserver, ProcessNoise
from .optimal import LPPlan, OptimalPlan, lp_limit, lp_plan, lp_steps
from .ramp import Ramp, RampStart, s_curve_commands, tune_ramp
from .registry import (
    ALL_BASELINES,
    BASELINES,
    CONTROLLER_SPECS,
    CONTROLLER_TABLE,
    EXTRA_BASELINES,
    PER_PLANT_BASELINES,
    ControllerSpec,
    design_kwargs,
    make_baseline,
    make_baselines,
    supports,
    teachers,
)
from .shapers import ShapedSpeedController, convolve, ei_shaper, residual_vibration, zv_shaper, zvd_shaper
from .tracking import RobustTracking, TrackingPlan

__all__ = [
    "ALL_BASELINES",
    "BASELINES",
    "CONTROLLER_SPECS",
    "CONTROLLER_TABLE",
    "EXTRA_BASELINES",
    "PER_PLANT_BASELINES",
    "AdaptiveTracking",
    "Controller",
    "ControllerSpec",
    "DirectMove",
    "DirectStart",
    "DirectStop",
    "KalmanObserver",
    "LPPlan",
    "LQRController",
    "OptimalPlan",
    "ProcessNoise",
    "Ramp",
    "RampStart",
    "RampedSetPoint",
    "Replan",
    "RobustTracking",
    "ScheduleController",
    "SetPointLQR",
    "SetPointSpeed",
    "ShapedSpeedController",
    "TrackingPlan",
    "convolve",
    "design_kwargs",
    "ei_shaper",
    "fit_plant",
    "lp_limit",
    "lp_plan",
    "lp_steps",
    "lqr_gain",
    "make_baseline",
    "make_baselines",
    "make_direct",
    "residual_vibration",
    "s_curve_commands",
    "supports",
    "teachers",
    "tune_lqr",
    "tune_ramp",
    "zv_shaper",
    "zvd_shaper",
]
