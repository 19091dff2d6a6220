"""One episode of a controller through a task's env, scored with the task's yardsticks.

The design checks of the baselines (tests, ``bench/bench_baselines_tasks.py``) run the stop and the
move here: the env of the task (``SlewCraneStop-v0``, ``SlewCraneMove-v0`` with its
``target_angle``) over the task's horizon, every RK4 substep recorded, SB3's ``predict`` loop, and
the env's own :meth:`~crane_env.env.SlewCraneEnv.yardsticks` (the task's band and reported figures).
"""

from __future__ import annotations

import math

import numpy as np

from crane_env import CONTROL_DT, DEFAULT_PARAMS, CraneParams, Rollout
from crane_env.tasks import Task, make_task


def task_episode(
    controller,
    task: "Task | str",
    target_angle: float | None = None,
    params: CraneParams | None = None,
    horizon: float | None = None,
) -> tuple[Rollout, dict[str, float | None]]:
    """The rollout and yardsticks of one episode of ``controller`` on ``task``'s env.

    :param target_angle: the move's target [degrees] (must match the controller's ``theta``).
    :param params: the plant (nominal by default).
    :param horizon: [s], the task's :meth:`~crane_env.tasks.base.Task.horizon` by default.
    """
    import gymnasium as gym

    import crane_env.env  # noqa: F401  (registers the envs)

    t = make_task(task)
    p = DEFAULT_PARAMS if params is None else params
    theta = math.radians(target_angle) if target_angle is not None else 0.0
    horizon = t.horizon(p, p.omega_star, theta) if horizon is None else horizon
    extra = {"target_angle": target_angle} if target_angle is not None else {}
    env = gym.make(t.env_id, params=p, episode_seconds=horizon, max_episode_steps=int(round(horizon / CONTROL_DT)),
                   record_substeps=True, **extra)  # fmt: skip
    try:
        obs, _ = env.reset(seed=0)
        state, start, done = None, np.ones(1, dtype=bool), False
        while not done:
            action, state = controller.predict(obs, state, start)
            obs, _, terminated, truncated, _ = env.step(action)
            start, done = np.zeros(1, dtype=bool), terminated or truncated
        return env.unwrapped.rollout(), env.unwrapped.yardsticks()
    finally:
        env.close()
