"""One episode of a controller through a task's env, scored with the task's yardsticks.

The design checks of the baselines (tests, ``bench/bench_baselines_tasks.py``) run the stop and the
move here: :func:`agents.evaluation.evaluate_controller` (the one rollout loop) on the env of the
task (``SlewCraneStop-v0``, ``SlewCraneMove-v0`` with its ``target_angle``) over the task's horizon.
"""

from __future__ import annotations

import math

from crane_env import DEFAULT_PARAMS, CraneParams, Rollout
from crane_env.tasks import Task, make_task


def task_episode(
    controller,
    task: Task | str,
    target_angle: float | None = None,
    params: CraneParams | None = None,
    horizon: float | None = None,
) -> tuple[Rollout, dict[str, float | None]]:
    """The rollout and yardsticks of one episode of ``controller`` on ``task``'s env.

    Args:
        target_angle: the move's target [degrees] (must match the controller's ``theta``).
        params: the plant (nominal by default).
        horizon: [s], the task's :meth:`~crane_env.tasks.base.Task.horizon` by default.
    """
    from agents.evaluation import evaluate_controller

    t = make_task(task)
    p = DEFAULT_PARAMS if params is None else params
    theta = math.radians(target_angle) if target_angle is not None else 0.0
    horizon = t.horizon(p, p.omega_star, theta) if horizon is None else horizon
    options = {"target_angle": target_angle} if target_angle is not None else None
    return evaluate_controller(controller, p, horizon, env_id=t.env_id, seed=0, options=options)
