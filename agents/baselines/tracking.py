"""The LP plan with LQR feedback around it: the ``tracking`` baseline (a two-degree-of-freedom design).

The ``optimal`` plan is open loop: on its own plant it ends at rest, off it the sway is left
uncorrected (spec §4's sweep). Here the task's plan (:func:`~agents.baselines.optimal.lp_plan`:
the start-up, the stop, the move by ``theta`` under its speed limit) is the feedforward and the
LQR gain of the task's ``lqr`` baseline closes the loop around the plan's own trajectory
(:class:`~agents.baselines.lqr.Reference`, :func:`~agents.baselines.lqr.track_law`), in relative
coordinates (:mod:`~agents.baselines.linear`)::

    M_cmd[k] = u_ref[k] - K (z[k] - z_ref[k])       k < K  (z_ref: the plan's states)
    M_cmd[k] = M0       - K (z[k] - z*)             after the plan

(start-up, stop: ``K`` without the integral entry; the move: with the angle error
``beta - beta_ref`` too, so that it ends at ``theta``, and the governor that keeps the feedback
from pushing the crane past ``omega*``; clipped to the plan's command bound). On the design plant
the error stays zero and the motion is the plan's; off it the feedback pulls the motion back onto
the plan. Being a state feedback at every step, it is also a teacher that labels any state
(:mod:`agents.kickstart`). With non-ideal ``sensors`` (spec §9) the feedback acts on the
estimate of a steady-state Kalman filter (:mod:`~agents.baselines.observer`), as the ``lqr``'s.
"""

from __future__ import annotations

import dataclasses

from crane_env import CraneParams

from ..base import Controller
from .lqr import TASK_LOG_WEIGHTS, Reference, lqr_gain, track_law
from .observer import observer_for
from .optimal import PlanLimits, lp_plan


class TrackingPlan(Controller):
    """The LP plan (under ``limits``, :class:`~agents.baselines.optimal.PlanLimits`) tracked by LQR feedback.

    Args:
        limits: the plan's limits (``None``: only the drive's).
        log_weights: the LQR weights (``None``: the task's :data:`~agents.baselines.lqr.TASK_LOG_WEIGHTS`).
        observer: the Kalman filter in front of the feedback (:func:`~agents.baselines.observer.observer_for`;
            ``None``: with non-ideal ``sensors``).
        process_noise: the filter's design knob (:class:`~agents.baselines.observer.ProcessNoise`).
    """

    name = "tracking"
    tasks = ("start", "stop", "move")

    def __init__(
        self,
        params: CraneParams | None = None,
        limits=None,
        log_weights=None,
        observer: bool | None = None,
        process_noise=None,
        **kwargs,
    ):
        super().__init__(params, **kwargs)
        self.observer = observer_for(self, observer, process_noise)
        p, w, task = self.params, self.target_speed, self.task
        self.limits = PlanLimits.coerce(limits)
        self.plan = lp_plan(p, w, self.dt, limits=self.limits, task=task, theta=self.theta)
        self.reference = Reference.simulate(p, self.plan.commands, w, self.dt, task, self.theta)
        weights = TASK_LOG_WEIGHTS[task.name] if log_weights is None else log_weights
        K = lqr_gain(p, w, weights, self.dt, position=task.target_position)
        self.K = K if task.target_position else K[:8]

    def torque(self, k, x, memory):
        limit = None if self.task.speed_limit is None else self.task.speed_limit * self.target_speed
        bound = self.limits.command * self.params.M_max
        return track_law(self.K, self.reference, k, x, self.params, bound, limit), memory

    def describe(self):
        out = {
            "name": self.name,
            "task": self.task.name,
            "plan_s": self.plan.seconds,
            "limits": dataclasses.asdict(self.limits),
            "target_speed": self.target_speed,
        }
        return out if self.observer is None else {**out, "observer": self.observer.describe()}


#: The stiffness spread a ``robust`` plan stands: spec §9's, the random envs' ``c`` within +-20 %.
ROBUST_STIFFNESS = 0.2
#: Its terminal bound off the design stiffness, in tolerance units (chosen on 40 plants of
#: SlewCraneInformed-v0 at reset seeds 2000000 on, not the benchmark's held-out ones: with realistic
#: sensors, median / 90th percentile 1.06 / 1.33 of the plant's limit, against 1.10 / 1.33 at 0.5 and
#: 1.17 / 1.76 for the plain ``tracking``).
ROBUST_BAND = 1.0


class RobustTracking(TrackingPlan):
    """``tracking`` with a plan that stands the unmeasured stiffness (spec §9: ``c`` within +-20 %).

    The LP plan keeps the design plant's zero residual and also ends within :data:`ROBUST_BAND` of
    the band's tolerances on the plants with ``c (1 +- 0.1, 0.2)`` (:attr:`PlanLimits.stiffness
    <agents.baselines.optimal.PlanLimits>`, a multi-model plan); the LQR(G) feedback is the
    ``tracking`` baseline's. Designed from the measured plant (an informed env), the unknown
    stiffness is what leaves ``tracking`` slow: given the true ``c``, its 12 slowest held-out plants
    of 100 fall from 1.7-2.9x their limit to 0.95x (11 of them).

    Args:
        limits: further plan limits (a :class:`~agents.baselines.optimal.PlanLimits` or dict); the
            ``stiffness`` and ``stiffness_band`` default to :data:`ROBUST_STIFFNESS`, :data:`ROBUST_BAND`.
    """

    name = "robust"

    def __init__(self, params: CraneParams | None = None, limits=None, **kwargs):
        given = dataclasses.asdict(PlanLimits.coerce(limits))
        if given["stiffness"] is None:  # (a band given with a spread, or alone, is kept)
            given["stiffness"] = ROBUST_STIFFNESS
            if not (isinstance(limits, dict) and "stiffness_band" in limits):
                given["stiffness_band"] = ROBUST_BAND
        super().__init__(params, limits=given, **kwargs)
