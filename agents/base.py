"""The controller protocol shared by SB3 models and the classical baselines.

Every controller answers Stable-Baselines3's
``predict(observation, state=None, episode_start=None, deterministic=True) -> (action, state)``
with actions in the environment's normalised space ``[-1, 1]`` (``M_cmd = a M_max``,
:class:`crane_env.env.SlewCraneEnv`), so one rollout loop (:mod:`agents.evaluation`)
evaluates them all.

The classical controllers derive from :class:`Controller`: a torque law on the full plant
state (reconstructed from the observation by :func:`crane_env.env.state_from_observation`, in
the task frame: the move's angles from its target), designed for *design* parameters and a task
(:mod:`crane_env.tasks`: the start-up by default, the stop, the move by a target angle), with its memory (step
counter, integrators) carried in SB3's recurrent ``state`` argument -- ``None`` starts an episode,
``episode_start`` restarts individual envs of a batch -- so a controller object is stateless and may drive a
batch.

Every controller takes the sensors it will see (``sensors=``: ``"ideal"``, the default,
``"realistic"``, a :class:`~crane_env.sensors.SensorConfig` or a dict of its fields; spec §9). A
full-state controller with non-ideal sensors estimates the state with a steady-state Kalman
filter (:class:`~agents.baselines.observer.KalmanObserver`, its :attr:`Controller.observer`)
instead of reading it off the observation; the filter's estimate and the commands it still has
to account for ride in the same recurrent state, after the torque law's memory.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from crane_env import CONTROL_DT, DEFAULT_PARAMS, CraneParams, Rollout
from crane_env.tasks import Task, make_task


class Controller:
    """Base class of the classical controllers (SB3's ``predict`` protocol over a torque law).

    Subclasses implement :meth:`torque`; a controller whose rollout does not come from the
    torque-controlled drive (the direct-on-line start) also overrides :meth:`rollout`.

    Args:
        params: design parameters (nominal by default): the model the controller is built
            for, which may differ from the plant it is evaluated on.
        target_speed: the task's reference speed [rad/s] (the start-up's target, the speed
            the stop brakes from, the move's limit); ``params.omega_star`` by default (spec §3).
        dt: control period [s] (the env's).
        task: the task (a :class:`~crane_env.tasks.base.Task` or its name; the start-up by default).
        theta: the target angle [rad] (the move's; the open-loop plans need it).
        sensors: the sensors the controller will see (ideal by default;
            :func:`crane_env.sensors.make_sensors`). Open-loop controllers ignore them; the full-state ones
            put a :attr:`observer` in front of their torque law when they are not ideal.
    """

    #: Short name used in tables and plots.
    name: str = "controller"
    #: Number of memory entries per env after the step counter.
    n_memory: int = 0

    #: The tasks a controller class supports (``None``: every task).
    tasks: tuple[str, ...] | None = None
    #: The state estimator in front of the torque law (``None``: the state read off the observation).
    observer: Any = None

    def __init__(
        self,
        params: CraneParams | None = None,
        target_speed: float | None = None,
        dt: float = CONTROL_DT,
        task: Task | str | None = None,
        theta: float = 0.0,
        sensors: Any = None,
    ):
        from crane_env.sensors import make_sensors

        self.sensors = make_sensors(sensors)
        self.task = make_task(task)
        if self.tasks is not None and self.task.name not in self.tasks:
            raise ValueError(
                f"controller {self.name!r} supports the tasks {', '.join(self.tasks)}, not {self.task.name!r}"
            )
        self.theta = float(theta)
        if not np.isfinite(self.theta):
            raise ValueError(f"theta must be finite, got {theta!r}")
        self.params = DEFAULT_PARAMS if params is None else params
        if not isinstance(self.params, CraneParams):
            raise ValueError(f"params must be a CraneParams, got {type(params).__name__}")
        self.target_speed = self.params.omega_star if target_speed is None else float(target_speed)
        if not (np.isfinite(self.target_speed) and self.target_speed > 0):
            raise ValueError(f"target_speed must be positive and finite, got {target_speed!r}")
        self.dt = float(dt)
        if not (np.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"dt must be positive and finite, got {dt!r}")

    # ------------------------------------------------------------------ to implement
    def torque(self, k: np.ndarray, x: np.ndarray, memory: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The commanded torque of one control period.

        Args:
            k: control step index per env ``(n,)`` (time ``k dt`` since the start).
            x: plant states ``(n, 9)`` (with ``beta = 0`` when reconstructed from observations).
            memory: ``(n, n_memory)`` controller memory.

        Returns:
            ``M_cmd`` ``(n,)`` [N m] (clipped to ``M_max`` afterwards) and the new memory.
        """
        raise NotImplementedError

    def command(
        self, k: np.ndarray, obs: np.ndarray, x: np.ndarray, memory: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The torque law of one control period given the observations too: :meth:`torque` by default;
        a controller that reads a task's signal off the observation (manual mode's set-point, spec §10)
        overrides this instead.

        Args:
            k, x, memory: as :meth:`torque`'s.
            obs: the observations ``(n, obs_dim)`` (float64) ``x`` was read from.
        """
        return self.torque(k, x, memory)

    def rollout(self, params: CraneParams, horizon: float) -> Rollout | None:
        """A rollout that does not go through the torque-drive env (``None``: use the env loop)."""
        return None

    # ------------------------------------------------------------------ protocol
    def initial_memory(self, n: int) -> np.ndarray:
        """Memory at an episode's start, ``(n, n_memory)``."""
        return np.zeros((n, self.n_memory))

    def state_of(self, observation: np.ndarray) -> np.ndarray:
        """Plant states ``(n, 9)`` from observations ``(n, obs_dim)`` (the env's reconstruction; an
        informed env's plant entries after the task's, :mod:`crane_env.sensors`, are not used: the
        controller is designed for its ``params``)."""
        from crane_env.core.layout import obs_dim
        from crane_env.env import state_from_observation

        obs = observation[:, : obs_dim(self.task)]
        return np.asarray(
            state_from_observation(obs, self.params, self.target_speed, self.task), dtype=np.float64
        )

    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """SB3's protocol: normalised actions for ``observation`` (one, or a batch on axis 0).

        Args:
            observation: ``(obs_dim,)`` or ``(n, obs_dim)``.
            state: the memory returned by the previous call (``None`` at an episode's start).
            episode_start: ``(n,)`` booleans; envs whose episode starts get fresh memory.
            deterministic: ignored (the classical controllers are deterministic).

        Returns:
            actions ``(1,)`` or ``(n, 1)`` in ``[-1, 1]`` (float32) and the new state ``(n, 1 +
            n_memory [+ observer.n_memory])``.
        """
        ob = self.observer
        obs, single, mem = self.batch(observation, state, episode_start, 0 if ob is None else ob.n_memory)
        n = obs.shape[0]
        k = mem[:, 0].astype(np.int64)
        if ob is None:
            M_cmd, memory = self.command(k, obs, self.state_of(obs), mem[:, 1:])
        else:
            split = mem.shape[1] - ob.n_memory
            x, post = ob.estimate(k, obs, mem[:, split:], self.state_of(obs))
            M_cmd, memory = self.command(k, obs, x, mem[:, 1:split])
        action = np.clip(np.asarray(M_cmd, dtype=np.float64) / self.params.M_max, -1.0, 1.0)
        action = action.astype(np.float32).reshape(n, 1)
        parts = [mem[:, 0] + 1.0, np.asarray(memory, dtype=np.float64).reshape(n, -1)]
        if ob is not None:  # the command as the env applies it: the float32 action times M_max
            parts.append(
                ob.advance(k, post, mem[:, split:], action[:, 0].astype(np.float64) * self.params.M_max)
            )
        new_state = np.column_stack(parts)
        return (action[0] if single else action), new_state

    def batch(
        self, observation, state, episode_start, n_extra: int = 0
    ) -> tuple[np.ndarray, bool, np.ndarray]:
        """:meth:`predict`'s arguments checked: the observations ``(n, obs_dim)`` (float64), whether one
        was given, and the recurrent state ``(n, 1 + n_memory + n_extra)`` (a copy; fresh where
        ``state`` is ``None`` or ``episode_start`` says so: zeros after :meth:`initial_memory`)."""
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        obs = obs[None] if single else obs
        if obs.ndim != 2:
            raise ValueError(
                f"observation must have shape (obs_dim,) or (n, obs_dim), got {np.shape(observation)}"
            )
        n = obs.shape[0]
        fresh = np.column_stack([np.zeros(n), self.initial_memory(n), np.zeros((n, n_extra))])
        if state is None:
            mem = fresh
        else:
            mem = np.array(state, dtype=np.float64, copy=True)
            if mem.size != fresh.size:
                raise ValueError(f"state must have shape {fresh.shape}, got {np.shape(state)}")
            mem = mem.reshape(fresh.shape)
        if episode_start is not None:
            restart = np.asarray(episode_start, dtype=bool).reshape(-1)
            if restart.shape != (n,):
                raise ValueError(f"episode_start must have shape ({n},), got {np.shape(episode_start)}")
            mem[restart] = fresh[restart]
        return obs, single, mem

    def describe(self) -> dict[str, Any]:
        """The design choices of this controller (for reports)."""
        return {"name": self.name, "target_speed": self.target_speed, "task": self.task.name}

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.describe().items() if k != "name")
        return f"{type(self).__name__}({args})"


class ScheduleController(Controller):
    """An open-loop command schedule: ``M_cmd[k]`` for ``k < K``, then ``hold`` (``M0`` by default).

    Args:
        commands: ``(K,)`` torques [N m], one per control period.
        hold: torque held after the schedule [N m] (``params.M0``: the steady motion's torque).
    """

    name = "schedule"

    def __init__(
        self, commands: np.ndarray, params: CraneParams | None = None, hold: float | None = None, **kwargs
    ):
        super().__init__(params, **kwargs)
        self.commands = np.asarray(commands, dtype=np.float64).reshape(-1)
        if not np.all(np.isfinite(self.commands)):
            raise ValueError("commands must be finite")
        self.hold = self.params.M0 if hold is None else float(hold)

    def schedule(self, k: np.ndarray) -> np.ndarray:
        """Commands at step indices ``k`` (any shape)."""
        k = np.asarray(k, dtype=np.int64)
        inside = (k >= 0) & (k < self.commands.size)
        return np.where(inside, self.commands[np.clip(k, 0, max(self.commands.size - 1, 0))], self.hold)

    def torque(self, k, x, memory):
        return self.schedule(k), memory

    def state_of(self, observation: np.ndarray) -> np.ndarray:
        """Open loop: the observation is not used."""
        return np.zeros((np.shape(observation)[0], 9))

    @property
    def duration(self) -> float:
        """Length of the schedule [s]."""
        return self.commands.size * self.dt
