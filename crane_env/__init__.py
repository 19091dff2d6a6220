"""SlewCrane: physics and Gymnasium environments for the slewing drive of a jib crane
whose load hangs as a double pendulum (gripper + payload).

"spec §N" in the code's docstrings and comments is section N of ``docs/spec.md`` (the model, the
parameters, the drives, the tasks and their yardsticks); "eq. N" its equation N (the paper's numbering)."""

from . import dynamics, metrics
from .core.reward import RewardConfig
from .env import SlewCraneEnv, SlewCraneMoveEnv, SlewCraneStopEnv, state_from_observation
from .integrators import AffineStep, rk4_affine_map, rk4_integrate, rk4_step
from .params import DEFAULT_PARAMS, CraneParams
from .sensors import SensorConfig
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
from .tasks import TASKS, Task, make_task
from .vector_env import SlewCraneVectorEnv

__all__ = [
    "CONTROL_DT",
    "DEFAULT_PARAMS",
    "N_SUBSTEPS",
    "TASKS",
    "AffineStep",
    "CraneParams",
    "RewardConfig",
    "Rollout",
    "SensorConfig",
    "SlewCraneEnv",
    "SlewCraneMoveEnv",
    "SlewCraneSB3VecEnv",
    "SlewCraneStopEnv",
    "SlewCraneVectorEnv",
    "Task",
    "TorqueDrivePlant",
    "dynamics",
    "make_task",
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
    """Register each task's variants with Gymnasium (once), one entry each, all :class:`SlewCraneEnv`
    (and :class:`SlewCraneVectorEnv`) with the task's name in their arguments: ``SlewCrane-v1``,
    ``SlewCraneRandom-v1``, ``SlewCraneInformed-v1``, ``SlewCraneStop-v1``, ... (the aligned reward,
    spec §11) and their ``-v0`` (deprecated: the first reward, ``reward="v0"``)."""
    import gymnasium

    from .core.config import EnvConfig

    for name, task in TASKS.items():
        steps = EnvConfig(task=name).n_steps  # episode_seconds / dt (400 steps for the start-up)
        for version in task.env_versions():
            for env_id, kwargs in task.versioned_ids(version).items():
                if env_id not in gymnasium.registry:
                    gymnasium.register(
                        id=env_id,
                        entry_point="crane_env.env:SlewCraneEnv",
                        vector_entry_point="crane_env.vector_env:SlewCraneVectorEnv",
                        max_episode_steps=steps,
                        kwargs={"task": name, **kwargs},
                    )


_register_envs()
