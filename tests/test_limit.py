"""crane_env.limit: the LP limit (spec §4, §8) in crane_env, the names agents has always imported it
by, and an episode's limit in seconds (episode_limit), cached."""

from __future__ import annotations

import math

import numpy as np
import pytest

import agents.baselines.linear as baselines_linear
import agents.baselines.optimal as optimal
import agents.baselines.plan as baselines_plan
import crane_env.limit as limit
from agents.per_plant import plant_limit
from crane_env import CONTROL_DT, DEFAULT_PARAMS
from crane_env.limit import episode_limit, lp_plan, lp_steps
from crane_env.limit.search import _lp_steps
from crane_env.tasks import MoveTask

P = DEFAULT_PARAMS


@pytest.mark.parametrize(
    "task, degrees, steps",
    # the nominal plant's limits before the solver moved (agents.baselines.optimal on main)
    [("start", 0.0, 79), ("stop", 0.0, 74), ("move", 15.0, 127), ("move", 45.0, 241)],
)
def test_the_moved_solver_gives_the_limits_it_gave_before(task, degrees, steps):
    theta = math.radians(degrees)
    assert lp_steps(P, task=task, theta=theta) == steps
    plan = lp_plan(P, task=task, theta=theta)
    assert plan.steps == steps and plan.seconds == pytest.approx(steps * CONTROL_DT)
    assert plan.commands.shape == (steps,) and plan.terminal_error < 1e-6
    assert np.abs(plan.commands).max() <= P.M_max * (1 + 1e-9)
    assert episode_limit(P, task, None, theta) == pytest.approx(steps * CONTROL_DT)


def test_agents_keeps_every_name_and_they_are_crane_envs():
    for name in (
        "lp_plan",
        "lp_steps",
        "lp_limit",
        "replan",
        "from_state",
        "PlanLimits",
        "LPPlan",
        "NO_LIMITS",
    ):
        assert getattr(optimal, name) is getattr(limit, name), name
    for name in ("_solve", "_farthest", "_system", "_terminal_system", "MAX_PLAN_SECONDS", "REACH_SMOOTHING"):
        assert getattr(optimal, name) is getattr(limit.lp, name), name
    for name in ("PlanLimits", "LPPlan", "NO_LIMITS", "STIFFNESS_POINTS"):
        assert getattr(baselines_plan, name) is getattr(limit.plan, name), name
    for name in (
        "relative_model",
        "relative_state",
        "full_state",
        "steady_motion",
        "tolerance_scale",
        "Z_BETA_D",
    ):
        assert getattr(baselines_linear, name) is getattr(limit.linear, name), name
    # what stays in agents: the baselines' own design helpers
    assert baselines_linear.total_inertia(P) > 0 and callable(baselines_linear.pendulum_share)
    assert optimal.OptimalPlan(P).plan is lp_plan(P)


def test_episode_limit_is_lp_steps_in_seconds_cached_per_kind_speed_and_angle():
    theta = math.radians(45.0)
    first = episode_limit(P, "move", None, theta)
    before = _lp_steps.cache_info()
    # the same entry: the default speed given or not, the task by name or as an instance with options
    assert episode_limit(P, "move", P.omega_star, theta) == first
    assert episode_limit(P, MoveTask(target_angle_range=(20.0, 40.0)), None, theta) == first
    assert lp_plan(P, task="move", theta=theta).seconds == first
    after = _lp_steps.cache_info()
    assert after.misses == before.misses and after.hits >= before.hits + 2
    # the tasks without a target angle ignore theta; the start-up is the default task
    assert episode_limit(P, "start", None, 1.0) == episode_limit(P) == pytest.approx(3.95)
    assert episode_limit(P, "stop") == pytest.approx(3.70)
    # another speed, another plant: other entries, other limits
    assert episode_limit(P, "start", 0.5 * P.omega_star) < episode_limit(P, "start")
    heavy = P.replace(m=3000.0)
    assert episode_limit(heavy, "start") > episode_limit(P, "start")
    assert plant_limit(heavy, None, "start") == episode_limit(heavy, "start")


def test_episode_limit_follows_the_control_period():
    # a period of 0.1 s (the same 5 ms RK4 substeps): a whole number of its periods, and no shorter
    # than the 50 ms limit (each of its plans is a 50 ms plan holding every command twice)
    coarse = episode_limit(P, "start", dt=0.1, n_sub=20)
    assert coarse == pytest.approx(round(coarse / 0.1) * 0.1)
    assert coarse >= episode_limit(P, "start") - 1e-9
