"""The physical limit of a task: its time-optimal zero-residual plan (spec §4, §8), the yardstick
every controller's ``time_to_usable`` is measured against and the plan of the ``optimal`` baseline
(:mod:`agents.baselines.optimal`).

For the start-up, and alike for every task of :mod:`crane_env.tasks`: the task gives the start
(the stop's steady slewing, the move's rest ``theta`` before its target), the terminal state (the
steady motion at its final speed; the move's also at ``beta = theta``) and, for the move, the speed
limit ``beta' <= omega*`` at every control step (spec §8).

With the command held for one control period and ``|M_cmd| <= M_max``, the state after ``K``
periods is affine in the commands (the plant's 50 ms map, in relative coordinates since the
absolute angle is free, :mod:`~crane_env.limit.linear`)::

    z_K = F^K z_0 + sum_j F^(K-1-j) (g u_j + h)

Requiring the steady motion at ``omega*`` at step ``K`` (``alpha-beta = M0/c``, both ropes
vertical, all rates ``omega*``, ``M = M0``: 8 equalities) is a linear program in ``u``;
bisection on ``K`` finds the smallest feasible one (feasibility is monotone: a plan of ``K``
periods followed by one period of ``M0`` in the steady motion is a plan of ``K+1``, and the
steady motion keeps every :class:`PlanLimits` limit that it can meet at all). At that ``K`` the LP's
objective picks a smooth plan among the feasible ones: the least total variation
``sum_k |u_k - u_(k-1)|`` (slack variables; ``u_(-1) = u_K = M0``). After the plan the drive
holds ``M0`` and, on the plant it was computed for, nothing moves but the steady rotation.

:class:`PlanLimits` adds optional limits, kept at every control step: a smaller command bound,
the payload's swing ``|d_p|`` and the elastic torque ``|Mc|`` (both affine in the state, so the
problem stays an LP). They give the shortest start under a swing or a load limit, a design
figure in its own right and a teacher for :mod:`agents.demo_starts`.

=============  ======================================================================================
module         what it defines
=============  ======================================================================================
``linear``     the relative coordinates ``z`` and the plant's control-period map in them
``plan``       :class:`PlanLimits` (the limits besides the terminal state), :class:`LPPlan` (a plan)
``lp``         the LP of a plan of ``K`` periods, solved by HiGHS; the move's table of farthest targets
``search``     the bisection on ``K``: :func:`lp_steps`, :func:`lp_plan`, :func:`replan`,
               :func:`lp_limit`, :func:`episode_limit`,
               :func:`segment_limit` (manual mode)
=============  ======================================================================================

Its place in the layering: physics and tasks -> ``limit`` -> ``core`` -> the shells
(``tests/test_imports.py``): it imports neither ``core`` nor a shell, and the tasks do not import it.
:mod:`crane_env`'s ``__init__`` does not import it either: SciPy's ``optimize`` is loaded on the first
``import crane_env.limit``.
"""

from .plan import NO_LIMITS, STIFFNESS_POINTS, LPPlan, PlanLimits
from .search import (
    MAX_PLAN_SECONDS,
    episode_limit,
    from_state,
    lp_limit,
    lp_plan,
    lp_steps,
    replan,
    segment_limit,
)

__all__ = [
    "MAX_PLAN_SECONDS",
    "NO_LIMITS",
    "STIFFNESS_POINTS",
    "LPPlan",
    "PlanLimits",
    "episode_limit",
    "from_state",
    "lp_limit",
    "lp_plan",
    "lp_steps",
    "replan",
    "segment_limit",
]
