"""SlewCrane: physics and Gymnasium environments for the slewing drive of a jib crane
whose load hangs as a double pendulum (gripper + payload). See ``SPEC.md`` §1-4."""

from . import dynamics, metrics
from .integrators import AffineStep, rk4_affine_map, rk4_integrate, rk4_step
from .params import DEFAULT_PARAMS, CraneParams
from .simulate import (
    CONTROL_DT,
    N_SUBSTEPS,
    Rollout,
    TorqueDrivePlant,
    simulate_commands,
    simulate_direct_start,
    simulate_feedback,
    torque_drive_plant,
)
from .env import SlewCraneEnv, SlewCraneMoveEnv, SlewCraneStopEnv, state_from_observation
from .sensors import SensorConfig
from .task import RewardConfig
from .tasks import TASKS, Task, make_task
from .vector_env import SlewCraneVectorEnv

__all__ = [
    "AffineStep",
    "TASKS",
    "Task",
    "make_task",
    "CONTROL_DT",
    "CraneParams",
    "DEFAULT_PARAMS",
    "N_SUBSTEPS",
    "RewardConfig",
    "SensorConfig",
    "Rollout",
    "SlewCraneEnv",
    "SlewCraneMoveEnv",
    "SlewCraneStopEnv",
    "SlewCraneSB3VecEnv",
    "SlewCraneVectorEnv",
    "TorqueDrivePlant",
    "dynamics",
    "metrics",
    "rk4_affine_map",
    "rk4_integrate",
    "rk4_step",
    "simulate_commands",
    "simulate_direct_start",
    "simulate_feedback",
    "state_from_observation",
    "torque_drive_plant",
]


def __getattr__(name: str):
    # SlewCraneSB3VecEnv imports Stable-Baselines3 (and torch): only on first access
    if name == "SlewCraneSB3VecEnv":
        from .vector_env import SlewCraneSB3VecEnv

        return SlewCraneSB3VecEnv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _register_envs() -> None:
    """Register each task's env, its randomised version and its informed one with Gymnasium (once):
    ``SlewCrane-v0``, ``SlewCraneRandom-v0``, ``SlewCraneInformed-v0``, ``SlewCraneStop-v0``, ..."""
    import gymnasium

    from .env import EnvConfig

    for name, task in TASKS.items():
        steps = EnvConfig(task=name).n_steps  # episode_seconds / dt (400 steps for the start-up)
        for env_id, kwargs in task.env_variants().items():
            if env_id not in gymnasium.registry:
                gymnasium.register(
                    id=env_id,
                    entry_point=f"crane_env.env:{task.env_class}",
                    vector_entry_point=f"crane_env.vector_env:{task.env_class.replace('Env', 'VectorEnv')}",
                    max_episode_steps=steps,
                    kwargs=kwargs,
                )


_register_envs()
