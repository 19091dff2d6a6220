"""The types of an LP plan, :class:`PlanLimits` and :class:`LPPlan`: they live in
:mod:`crane_env.limit.plan` with the LP limit (spec §4, §8); their names are re-exported here.
"""

from crane_env.limit.plan import NO_LIMITS, STIFFNESS_POINTS, LPPlan, PlanLimits

__all__ = ["NO_LIMITS", "STIFFNESS_POINTS", "LPPlan", "PlanLimits"]
