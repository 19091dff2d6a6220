"""The adversaries of the reward's alignment check (spec §11), and the replay that puts a controller
with its own rollout (the direct-on-line start) into the torque-drive env.

A reward is checked against controllers that a badly made reward would rank too high (spec §11:
"the direct start, full torque held throughout, a controller that keeps pumping the sway to the
episode's end, and, on the move, the LP plan with 10 % overspeed allowed"). Built here:

* :func:`replayed` -- a controller whose rollout does not come from the torque-drive env (the
  start-up's ``direct``, the induction motor switched onto the grid, spec §3) as the schedule of
  its drive torque ``M(t)`` sampled at the start of every control period, which the env then
  holds (the env takes nothing but a torque command; the drive's lag ``tau_M`` is applied again on
  top, so the replay is the direct start's torque, not its exact motion). Every other controller
  is returned as it is (the stop's and the move's ``direct`` are torque schedules already).
* :class:`FullTorque` -- ``M_cmd = M_max`` towards the task's goal at every step, never released:
  ``+M_max`` for the start-up and the move, ``-M_max`` (the brake never let go) for the stop.
* :class:`SwayPump` -- ``M_cmd = M_max sign(nu1')`` (the gripper rope's angular rate, observation
  entry 6 of every task), bang-bang in phase with the swing: every half period adds to the
  pendulum's energy until the sway limit (0.5 rad) ends the episode, terminated.
* :func:`overspeed_plan` -- the move's LP plan (:func:`~agents.baselines.optimal.lp_plan`) under
  the speed cap ``beta' <= 1.1 omega*`` instead of ``omega*``: the LP takes the cap as its ``omega``
  (``speed_limit * omega``), and the move's start (rest at ``-theta`` in the task frame) and end
  (rest at the target) do not depend on ``omega``, so the plan covers the same ``theta`` and ends
  with the same zero residual, only sooner. It runs open loop in the env of the rated ``omega*``,
  whose band it meets earlier than the LP limit allows: spec §11 scores a move faster than
  ``1.02 omega*`` as never usable (:mod:`agents.alignment`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from crane_env import CONTROL_DT, CraneParams
from crane_env.tasks import Task, make_task

from .base import Controller, ScheduleController
from .baselines.optimal import lp_plan

#: The overspeed the move's adversarial LP plan is allowed (spec §11): 10 %.
OVERSPEED = 0.10
#: The observation entry of the gripper rope's rate ``nu1' / (0.2 rad/s)`` (every task's entry 6).
ROPE_RATE_OBS = 6


def replayed(controller: Any, params: CraneParams, horizon: float, dt: float = CONTROL_DT) -> Any:
    """``controller`` as the env can run it: one with its own rollout (``rollout(params, horizon)``
    not ``None``: the direct-on-line start) becomes the schedule of its drive torque sampled every
    ``dt``; any other is returned unchanged."""
    own = getattr(controller, "rollout", None)
    rollout = own(params, horizon) if callable(own) else None
    if rollout is None:
        return controller
    steps = round(horizon / dt)
    commands = np.interp(np.arange(steps) * dt, rollout.t, rollout.M)
    sched = ScheduleController(commands, params, task=controller.task, theta=controller.theta)
    sched.name = getattr(controller, "name", sched.name)
    return sched


def goal_sign(task: Task | str | None) -> float:
    """The sign of the torque that drives ``task`` towards its goal from its start: ``+1`` for the
    start-up and the move (speed up), ``-1`` for the stop (brake)."""
    t = make_task(task)
    return -1.0 if t.final_speed < 1.0 and not t.target_position else 1.0


class FullTorque(ScheduleController):
    """Full torque towards the task's goal held throughout (:func:`goal_sign`), never released
    (spec §11's adversary)."""

    name = "full_torque"
    tasks = None

    def __init__(self, params: CraneParams | None = None, **kwargs: Any):
        super().__init__(np.zeros(1), params, **kwargs)
        self.hold = goal_sign(self.task) * self.params.M_max
        self.commands[:] = self.hold


class SwayPump(Controller):
    """``M_cmd = M_max sign(nu1')``: keeps pumping the sway until the episode ends (spec §11's
    adversary); reads the rope rate off the observation (entry :data:`ROPE_RATE_OBS`)."""

    name = "pump"

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """SB3's protocol: ``+-1`` by the sign of the gripper rope's rate (``+1`` at rest)."""
        obs, single, mem = self.batch(observation, state, episode_start)
        action = np.where(obs[:, ROPE_RATE_OBS] < 0.0, -1.0, 1.0).astype(np.float32).reshape(-1, 1)
        mem[:, 0] += 1.0
        return (action[0] if single else action), mem


def overspeed_plan(
    params: CraneParams,
    target_speed: float | None = None,
    theta: float = 0.0,
    overspeed: float = OVERSPEED,
    task: Task | str = "move",
) -> ScheduleController:
    """The move's LP plan to ``theta`` [rad] with ``beta' <= (1 + overspeed) omega*`` (see the
    module docstring), as an open-loop schedule; ``ValueError`` for a task without a speed cap."""
    t = make_task(task)
    if t.speed_limit is None:
        raise ValueError(f"overspeed_plan: the {t.name} task has no speed cap to exceed")
    w = params.omega_star if target_speed is None else float(target_speed)
    plan = lp_plan(params, (1.0 + overspeed) * w, task=t, theta=theta)
    sched = ScheduleController(plan.commands, params, target_speed=w, task=t, theta=theta)
    sched.name = f"optimal_overspeed_{round(100 * overspeed)}"
    return sched


#: The adversaries by name: ``(design params, task, theta, target_speed) -> controller``; ``None``
#: where the task has none (the overspeed plan needs a speed cap). ``direct`` is the baselines'.
ADVERSARIES = {
    "full_torque": lambda p, task, theta, w: FullTorque(p, task=task, theta=theta, target_speed=w),
    "pump": lambda p, task, theta, w: SwayPump(p, task=task, theta=theta, target_speed=w),
    "optimal_overspeed": lambda p, task, theta, w: (
        overspeed_plan(p, w, theta, task=task) if make_task(task).speed_limit is not None else None
    ),
}


def adversary_names(task: Task | str | None) -> list[str]:
    """The adversaries of :data:`ADVERSARIES` that ``task`` has (the overspeed plan: the move only)."""
    t = make_task(task)
    return [n for n in ADVERSARIES if n != "optimal_overspeed" or t.speed_limit is not None]


def make_adversary(name: str, params: CraneParams, task: Task | str, theta: float = 0.0, w=None) -> Any:
    """The adversary ``name`` for ``params`` and ``task`` (``ValueError`` for an unknown one or one
    the task does not have)."""
    if name not in ADVERSARIES:
        raise ValueError(f"unknown adversary {name!r}; choose from {', '.join(ADVERSARIES)}")
    if name not in adversary_names(task):
        raise ValueError(f"adversary {name!r} has no version for the {make_task(task).name} task")
    ctrl = ADVERSARIES[name](params, task, theta, params.omega_star if w is None else w)
    ctrl.name = name
    return ctrl


__all__ = [
    "ADVERSARIES",
    "OVERSPEED",
    "FullTorque",
    "SwayPump",
    "adversary_names",
    "goal_sign",
    "make_adversary",
    "overspeed_plan",
    "replayed",
]
