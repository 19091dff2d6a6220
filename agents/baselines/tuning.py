"""Design-time tuning of the baselines: many candidate designs simulated at once on the design plant.

:func:`batch_closed_loop` runs ``n`` closed loops side by side on the torque-controlled drive
(the plant's 50 ms affine map, batched) and scores them with the spec §4 yardsticks
(:func:`crane_env.metrics.rollout_metrics`, sampled once per control period -- coarser than
the evaluation's RK4 substeps, which is all a scan needs). It is a design tool only; every
evaluation goes through :func:`agents.evaluation.evaluate_controller`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from crane_env import CONTROL_DT, CraneParams, Rollout, metrics, torque_drive_plant
from crane_env import dynamics as dyn
from crane_env.tasks import START, Task

TorqueFn = Callable[[int, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

#: Horizon of the tuning scans [s] (spec §4's evaluation horizon).
TUNING_HORIZON = metrics.HORIZON


def batch_closed_loop(
    p: CraneParams,
    torque: TorqueFn,
    n: int,
    n_memory: int = 0,
    horizon: float | None = None,
    dt: float = CONTROL_DT,
    omega: float | None = None,
    task: Task = START,
    theta: float = 0.0,
) -> dict[str, np.ndarray]:
    """Yardsticks ``{name: (n,)}`` of ``n`` closed loops ``M_cmd, mem = torque(k, x, mem)`` of ``task``
    (the start-up by default: from eq. 17), from the task's start, scored with the task's yardsticks.

    Args:
        torque: batched law: step index ``k``, task-frame states ``(n, 9)``, memory ``(n, n_memory)``.
        horizon: [s]; the task's evaluation horizon by default (:data:`TUNING_HORIZON` for the start-up).
        omega: the task's reference speed (``p.omega_star`` by default).
        theta: the target angle [rad] (the move's).

    Returns:
        the yardsticks, plus ``final_speed_error``: ``|beta'/omega - final_speed|`` at the horizon.
    """
    plant = torque_drive_plant(p, dt)
    omega = p.omega_star if omega is None else float(omega)
    horizon = task.horizon(p, omega, theta) if horizon is None else horizon
    steps = round(horizon / dt)
    x = np.broadcast_to(task.initial_state(p, omega, theta), (n, dyn.N_TORQUE)).copy()
    mem = np.zeros((n, n_memory))
    X = np.empty((steps + 1, n, dyn.N_TORQUE))
    X[0] = x
    for k in range(steps):
        u, mem = torque(k, x, mem)
        x = plant.step(x, u)
        X[k + 1] = x
    rollout = Rollout.from_states(np.arange(steps + 1) * dt, task.to_absolute(X, theta), p)
    out = metrics.rollout_metrics(rollout, p, omega, task=task, theta=theta)
    out["final_speed_error"] = np.abs(X[-1, :, 5] / omega - task.final_speed)
    return out


#: A tuned start must end closer to the target than the band requires: |beta'/omega - 1| below this.
FINAL_SPEED_TOL = 0.25 * metrics.SPEED_TOL


def score(m: dict[str, np.ndarray], horizon: float = TUNING_HORIZON, converge: bool = False) -> np.ndarray:
    """The tuning objective: ``time_to_usable``, ``horizon`` when it is not reached.

    Args:
        converge: also count as not reached when the final speed error exceeds :data:`FINAL_SPEED_TOL`
            (a controller with integral action must converge to the target, not just enter the band).
    """
    s = np.nan_to_num(m["time_to_usable"], nan=horizon)
    return np.where(m["final_speed_error"] <= FINAL_SPEED_TOL, s, horizon) if converge else s
