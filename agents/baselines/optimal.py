"""The ``optimal`` baseline: the task's time-optimal zero-residual plan (spec §4, §8's physical limit),
open loop, then ``M0``.

The LP and its bisection live in :mod:`crane_env.limit` (the env reports each episode's limit from
there); their names are re-exported here, where the baselines, the evaluation and the benchmarks
have always imported them (``lp_plan``, ``lp_steps``, ``lp_limit``, ``replan``, ``from_state``,
``PlanLimits``, ``LPPlan`` and the solver's helpers).
"""

from __future__ import annotations

import dataclasses

from crane_env import CONTROL_DT, CraneParams
from crane_env.limit.lp import (  # noqa: F401  (the names of agents.baselines.optimal)
    MAX_PLAN_SECONDS,
    REACH_SMOOTHING,
    _by_reach,
    _farthest,
    _limit_rows,
    _reach_plan,
    _reach_steps,
    _responses,
    _solve,
    _system,
    _terminal_system,
    _tv_linprog,
    _with_held,
)
from crane_env.limit.plan import NO_LIMITS, STIFFNESS_POINTS, LPPlan, PlanLimits  # noqa: F401
from crane_env.limit.search import (  # noqa: F401
    _from_state_class,
    _lp_plan,
    _lp_steps,
    _plan_key,
    from_state,
    lp_limit,
    lp_plan,
    lp_steps,
    replan,
)

from ..base import ScheduleController


class OptimalPlan(ScheduleController):
    """The task's LP plan for the design parameters, open loop, then ``M0`` (spec §4 / §8's physical
    limit)."""

    name = "optimal"

    def __init__(self, params: CraneParams | None = None, limits: PlanLimits | dict | None = None, **kwargs):
        from crane_env import DEFAULT_PARAMS

        p = DEFAULT_PARAMS if params is None else params
        self.limits = PlanLimits.coerce(limits)
        self.plan = lp_plan(
            p,
            kwargs.get("target_speed"),
            kwargs.get("dt", CONTROL_DT),
            limits=self.limits,
            task=kwargs.get("task"),
            theta=kwargs.get("theta", 0.0),
        )
        super().__init__(self.plan.commands, p, **kwargs)

    def describe(self):
        out = {
            "name": self.name,
            "task": self.task.name,
            "lp_limit_s": self.plan.seconds,
            "steps": self.plan.steps,
            "target_speed": self.target_speed,
        }
        if self.limits != NO_LIMITS:
            out["limits"] = dataclasses.asdict(self.limits)
        return out
