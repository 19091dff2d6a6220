"""The LP plan with LQR feedback around it: the ``tracking`` baseline (a two-degree-of-freedom start).

The ``optimal`` plan is open loop: on its own plant it ends at rest, off it the sway is left
uncorrected (SPEC §4's sweep). Here the plan is the feedforward and the LQR gain of the
``lqr`` baseline closes the loop around the plan's own trajectory, in relative coordinates
(:mod:`~agents.baselines.linear`)::

    M_cmd[k] = u_ref[k] - K (z[k] - z_ref[k])       k < K  (z_ref: the plan's states)
    M_cmd[k] = M0       - K (z[k] - z*)             after the plan

(``K`` without the integral entry; clipped to the plan's command bound). On the design plant the
error stays zero and the start is the plan's; off it the feedback pulls the motion back onto
the plan. Being a state feedback at every step, it is also a teacher that labels any state
(:mod:`agents.kickstart`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from crane_env import N_SUBSTEPS, CraneParams

from ..base import Controller
from .linear import relative_model, relative_state
from .lqr import DEFAULT_LOG_WEIGHTS, lqr_gain
from .optimal import PlanLimits, _responses, lp_plan


class TrackingPlan(Controller):
    """The LP plan (under ``limits``, :class:`~agents.baselines.optimal.PlanLimits`) tracked by LQR feedback.

    :param limits: the plan's limits (``None``: only the drive's).
    :param log_weights: the LQR weights (:data:`~agents.baselines.lqr.DEFAULT_LOG_WEIGHTS`).
    """

    name = "tracking"
    tasks = ("start",)

    def __init__(self, params: CraneParams | None = None, limits=None, log_weights=DEFAULT_LOG_WEIGHTS, **kwargs):
        super().__init__(params, **kwargs)
        p, w = self.params, self.target_speed
        self.limits = PlanLimits.coerce(limits)
        self.plan = lp_plan(p, w, self.dt, limits=self.limits)
        Z, c = _responses(p, w, self.plan.steps, self.dt, N_SUBSTEPS)
        self.z_ref = Z[:-1] @ (self.plan.commands / p.M_max) + c[:-1]  # (K, 8): the state at each step
        self.model = relative_model(p, w, self.dt)
        self.K = lqr_gain(p, w, log_weights, self.dt)[:8]

    def torque(self, k, x, memory):
        p = self.params
        z = relative_state(x)
        inside = k < self.plan.steps
        i = np.clip(k, 0, self.plan.steps - 1)
        ref = np.where(inside[:, None], self.z_ref[i], self.model.target)
        u_ref = np.where(inside, self.plan.commands[i], p.M0)
        u = u_ref - (z - ref) @ self.K
        bound = self.limits.command * p.M_max
        return np.clip(u, -bound, bound), memory

    def describe(self):
        return {"name": self.name, "plan_s": self.plan.seconds, "limits": dataclasses.asdict(self.limits), "target_speed": self.target_speed}
