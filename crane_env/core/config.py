"""The constructor arguments the single and the vector env share, validated once: :class:`EnvConfig`."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..params import DEFAULT_PARAMS, CraneParams
from ..sensors import PLANT_BOUND, PLANT_ENTRIES, SensorConfig, make_sensors
from ..tasks import Task, make_task
from .account import Account, make_account
from .episode import (
    NOISE_STREAM,
    check_param_ranges,
    check_target_speed,
    default_param_ranges,
    merge_param_ranges,
    positive,
    start_states_value,
)
from .layout import N_OUT, OBS_DIM, obs_high
from .maps import TaskMaps, task_maps
from .observation import ObservationSpec
from .ops import SCALAR
from .program import new_program
from .reward import RewardConfig, fill_program, reward_rows_read

#: The longest episode an env accepts [control steps] (its recording is allocated per episode).
MAX_EPISODE_STEPS = 10_000_000
#: The rewards an env can have (its ``reward`` argument): the aligned one of spec §11 (the ``-v1``
#: envs', :mod:`crane_env.core.account`) and the ``-v0`` envs' (deprecated; the task's weights of
#: :func:`crane_env.core.reward.reward`). ``reward_config`` overrides the chosen one's fields.
REWARDS = ("aligned", "v0")
#: The render modes of the envs.
RENDER_MODES = ("human", "rgb_array")


@dataclass(frozen=True)
class EnvConfig:
    """The constructor arguments shared by the single and the vector env, validated.

    ``param_ranges`` holds the ranges actually drawn (the defaults updated with the given
    ones) when ``randomize``, else ``None``; ``reward_config`` is always a :class:`RewardConfig`
    (a mapping overrides the task's default weights); ``task`` a :class:`~crane_env.tasks.base.Task`;
    ``episode_seconds`` ``None`` is the task's default; ``limit`` whether an episode's end reports its
    LP limit and ratio (``None``, auto: when neither the plant nor the target angle is drawn per
    episode; a bool after validation).

    Raises:
        ValueError: naming the argument, for a bad value.
    """

    params: CraneParams | None = None
    dt: float = 0.05
    n_substeps: int = 10
    episode_seconds: float | None = None
    target_speed: float | None = None
    randomize: bool = False
    param_ranges: Mapping[str, tuple[float, float]] | None = None
    render_mode: str | None = None
    record_substeps: bool = False
    reward_config: RewardConfig | Mapping[str, float] | None = None
    start_states: Any = None
    start_fraction: float = 1.0
    task: Task | str | None = None
    sensors: SensorConfig | str | Mapping[str, Any] | None = None
    informed: bool = False
    start_plants: Any = None
    task_kwargs: Mapping[str, Any] = field(default_factory=dict)
    reward: str = "aligned"
    limit: bool | None = None

    def __post_init__(self) -> None:
        fix = lambda name, value: object.__setattr__(self, name, value)  # noqa: E731 (frozen)
        task = make_task(self.task, **self.task_kwargs)
        fix("task", task)
        fix("sensors", make_sensors(self.sensors))
        if self.episode_seconds is None:
            fix("episode_seconds", task.episode_seconds)
        params = DEFAULT_PARAMS if self.params is None else self.params
        if not isinstance(params, CraneParams):
            raise ValueError(f"params must be a CraneParams or None, got {params!r}")
        fix("params", params)
        fix("dt", positive("dt", self.dt))
        n_sub = self.n_substeps
        if isinstance(n_sub, bool) or not isinstance(n_sub, (int, np.integer)) or n_sub < 1:
            raise ValueError(f"n_substeps must be a positive integer, got {n_sub!r}")
        fix("n_substeps", int(n_sub))
        T = positive("episode_seconds", self.episode_seconds)
        fix("episode_seconds", T)
        steps = T / self.dt
        if not steps <= MAX_EPISODE_STEPS:
            raise ValueError(
                f"episode_seconds / dt = {T:g} / {self.dt:g} s is {steps:.3g} control steps; "
                f"an episode has at most {MAX_EPISODE_STEPS:g}"
            )
        n = round(steps)
        if n < 1 or abs(n * self.dt - T) > 1e-9 * max(1.0, T):
            raise ValueError(f"episode_seconds ({T}) must be a whole number of control periods dt={self.dt}")
        fix("target_speed", check_target_speed(self.target_speed, params))
        for name in ("randomize", "record_substeps", "informed"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be a bool, got {getattr(self, name)!r}")
            fix(name, bool(getattr(self, name)))
        if self.param_ranges is not None and not self.randomize:
            raise ValueError("param_ranges needs randomize=True (or SlewCraneRandom-v0)")
        if self.randomize:
            fix("param_ranges", merge_param_ranges(default_param_ranges(params), self.param_ranges))
            check_param_ranges(params, self.param_ranges)
        if self.render_mode is not None and self.render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be one of {list(RENDER_MODES)} or None, got {self.render_mode!r}"
            )
        if self.reward not in REWARDS:
            raise ValueError(f"reward must be one of {list(REWARDS)}, got {self.reward!r}")
        if self.reward == "aligned":
            base = RewardConfig.aligned(**task.aligned_reward)
        else:
            base = RewardConfig(**task.reward_defaults)
        fix("reward_config", RewardConfig.coerce(self.reward_config, base))
        self.reward_config.check(task)
        if self.start_states is not None:
            fix("start_states", start_states_value(self.start_states))
        if self.start_plants is not None:
            plants = tuple(self.start_plants) if not isinstance(self.start_plants, CraneParams) else None
            if (
                self.start_states is None
                or plants is None
                or len(plants) != len(self.start_states)
                or not all(isinstance(q, CraneParams) for q in plants)
            ):
                raise ValueError(
                    "start_plants must be a sequence of CraneParams, one per row of start_states"
                )
            fix("start_plants", plants)
        if self.limit is not None and not isinstance(self.limit, (bool, np.bool_)):
            raise ValueError(f"limit must be True, False or None (auto), got {self.limit!r}")
        fix(
            "limit",
            (not self.randomize and not task.draws_target) if self.limit is None else bool(self.limit),
        )
        f = self.start_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 <= f <= 1.0:
            raise ValueError(f"start_fraction must be a number in [0, 1], got {f!r}")
        fix("start_fraction", float(f))

    @classmethod
    def of(cls, **kwargs: Any) -> EnvConfig:
        """The config of an env's keyword arguments: its fields, and the task's arguments (the rest,
        ``task_kwargs``: the move's ``target_angle``, ...; :func:`~crane_env.tasks.make_task` refuses
        unknown ones, naming them)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"task_kwargs"}
        known = {k: v for k, v in kwargs.items() if k in names}
        return cls(**known, task_kwargs={k: v for k, v in kwargs.items() if k not in names})

    def draw_start(self, rng: np.random.Generator) -> tuple[np.ndarray, CraneParams | None] | None:
        """A state of ``start_states`` with probability ``start_fraction`` (drawn with ``rng``) and its
        plant (``start_plants``' entry, else ``None``: the episode's own), else ``None`` (rest)."""
        if self.start_states is None or not rng.random() < self.start_fraction:
            return None
        i = rng.integers(len(self.start_states))
        return self.start_states[i], None if self.start_plants is None else self.start_plants[i]

    def observation_high(self) -> np.ndarray:
        """The observation's bounds (float32): the task's (:func:`~crane_env.core.layout.obs_high`), then the
        plant entries' if ``informed`` (:data:`~crane_env.sensors.PLANT_ENTRIES`)."""
        high = obs_high(self.task)
        if self.informed:
            high = np.concatenate([high, np.full(len(PLANT_ENTRIES), PLANT_BOUND, np.float32)])
        return high

    @property
    def n_signal_rows(self) -> int:
        """The number of the task's signal rows (:meth:`~crane_env.tasks.base.Task.signal_rows`), 0 without
        signals (found by evaluating it once on zeros)."""
        task = self.task
        if not task.signal_names:
            return 0
        zeros = [0.0] * (N_OUT + task.n_extra)
        return len(task.signal_rows(zeros, (0.0,) * len(task.signal_names), SCALAR))

    @property
    def observation_spec(self) -> ObservationSpec:
        """The task's observation table (:func:`~crane_env.core.step.observe`)."""
        return ObservationSpec.of(self.task)

    def sensor_rows(self) -> tuple[int, tuple[int, ...]]:
        """The output rows :class:`~crane_env.sensors.Sensors` measures: their number (the
        observation's, :class:`~crane_env.core.step.ObservationSpec`) and the task's extra ones."""
        spec = self.observation_spec
        return spec.n_rows, spec.rows[OBS_DIM:]

    def noise_generator(
        self, seed: int | None, current: np.random.Generator | None
    ) -> np.random.Generator | None:
        """The generator of the sensors' noise and the plant measurement after ``reset(seed=seed)``:
        its own stream of ``seed`` (the plant draws do not depend on the sensors), ``current``
        without a seed, a fresh one at first; ``None`` for ideal, blind sensing (nothing to draw)."""
        if self.sensors.ideal and not self.informed:
            return None
        if seed is not None:
            return np.random.default_rng([int(seed), NOISE_STREAM])
        return current if current is not None else np.random.default_rng()

    def account(self) -> Account | None:
        """The aligned part of the reward (:class:`~crane_env.core.account.Account`), ``None`` if
        ``reward_config`` has none."""
        if not Account.active(self.reward_config):
            return None
        return make_account(self.reward_config, self.task, self.dt, self.n_steps)

    def program(self, observe: bool = False, f_col: int = 0) -> np.ndarray:
        """The step's program (:data:`~crane_env.core.program.PROGRAM`, a new one): the reward's ``v0``
        terms, its account, the observation's table, the task's trip; ``observe``: the single env's
        step writes the observation (ideal, blind sensing); ``f_col``: where its outputs start in the
        row it reads."""
        p = new_program()
        fill_program(self.reward_config, self.task, p)
        if (account := self.account()) is not None:
            account.fill(p)
        self.observation_spec.fill(p)
        p["observe"], p["f_col"] = int(observe), f_col
        if (level := self.task.trip_level()) is not None:
            p["trip"], p["trip_level"] = 1, level
        return p

    def reward_rows(self) -> tuple[int, ...]:
        """The output rows the reward reads (its ``v0`` terms' and its aligned part's)."""
        cfg = self.reward_config
        return tuple(sorted(set(reward_rows_read(cfg, self.task)) | set(Account.rows_read(cfg, self.task))))

    @property
    def n_steps(self) -> int:
        """Control steps in an episode (``episode_seconds / dt``)."""
        return round(self.episode_seconds / self.dt)

    def maps(self, params: CraneParams, target_speed: float) -> TaskMaps:
        """The cached :func:`~crane_env.core.maps.task_maps` of an episode."""
        return task_maps(params, target_speed, self.dt, self.n_substeps, self.task)
