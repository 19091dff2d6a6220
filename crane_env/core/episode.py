"""One episode's set-up: the plant spread, ``reset`` options and the argument checks they share (spec §9)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import dynamics as dyn
from ..params import CraneParams
from ..sensors import PLANT_ENTRIES, Sensors, measure_plant, plant_entries
from ..tasks import START, Task
from . import kernels

N_STATE = dyn.N_TORQUE  # the plant state's entries

#: Ranges of the parameters drawn at each reset by ``SlewCraneRandom-v0`` (``c``: +-20 % of the base value).
DEFAULT_PARAM_RANGES: dict[str, tuple[float, float]] = {
    "m": (1000.0, 3000.0),
    "m1": (250.0, 1000.0),
    "l": (3.0, 8.0),
    "l1": (6.0, 15.0),
    "rho": (15.0, 35.0),
}
C_SPREAD = 0.2
_FIELDS = tuple(f.name for f in dataclasses.fields(CraneParams))
#: Keys of ``reset(options=...)`` besides the CraneParams fields.
OPTION_KEYS = ("target_speed", "param_ranges")


def default_param_ranges(base: CraneParams) -> dict[str, tuple[float, float]]:
    """:data:`DEFAULT_PARAM_RANGES` plus ``c`` within +-20 % of ``base.c``."""
    return {**DEFAULT_PARAM_RANGES, "c": ((1.0 - C_SPREAD) * base.c, (1.0 + C_SPREAD) * base.c)}


def merge_param_ranges(ranges: Mapping[str, tuple[float, float]], overrides: Mapping[str, Any] | None):
    """``ranges`` updated with ``overrides`` (``{field: (low, high)}``; ``None`` stops drawing a field).

    Raises:
        ValueError: for an unknown field, or a range that is not two finite numbers ``low <= high``.
    """
    if overrides is None:
        return dict(ranges)
    if not isinstance(overrides, Mapping):
        raise ValueError(f"param_ranges must be a mapping {{field: (low, high)}}, got {overrides!r}")
    out = dict(ranges)
    for name, rng in overrides.items():
        if name not in _FIELDS:
            raise ValueError(f"param_ranges: unknown CraneParams field {name!r}")
        if rng is None:
            out.pop(name, None)
            continue
        try:
            lo, hi = (float(v) for v in rng)
        except (TypeError, ValueError):
            raise ValueError(f"param_ranges[{name!r}] must be (low, high), got {rng!r}") from None
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise ValueError(f"param_ranges[{name!r}] must be finite with low <= high, got {rng!r}")
        out[name] = (lo, hi)
    return out


def check_param_ranges(base: CraneParams, ranges: Mapping[str, tuple[float, float]]) -> None:
    """Refuse ``ranges`` (over ``base``) if some plant they can draw is invalid, before any draw.

    CraneParams' constraints are positivity (worst at the ranges' lows) and ``M0`` below ``Mk``
    and ``M_max`` (worst at the highest ``M0``, the lowest ``Mk`` and ``M_max``): the plant at
    that corner is valid if and only if every drawable plant is.

    Raises:
        ValueError: naming the range and the constraint it breaks.
    """
    if not ranges:
        return
    corner = {name: (hi if name == "M0" else lo) for name, (lo, hi) in ranges.items()}
    try:
        base.replace(**corner)
    except ValueError as exc:
        raise ValueError(f"param_ranges can draw an invalid plant: {exc}") from None


def real_array(value: Any, what: str, shape: str) -> np.ndarray:
    """``value`` as a float64 array, if it holds real numbers (bool, int or float dtype).

    Complex numbers, strings, dates and objects are refused rather than cast (numpy would drop
    an imaginary part, parse ``"0.5"`` or count days).

    Raises:
        ValueError: naming ``what`` and the expected ``shape``, for anything else.
    """
    try:
        arr = value if isinstance(value, np.ndarray) else np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a float array of shape {shape}, got {value!r}") from None
    if arr.dtype.kind not in "biuf":
        raise ValueError(
            f"{what} must be real numbers (a float array of shape {shape}), got dtype {arr.dtype}"
        )
    return arr.astype(np.float64, copy=False)


def positive(name: str, value: Any) -> float:
    """``value`` as a positive finite float; else ``ValueError`` naming ``name``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be positive and finite, got {value!r}")
    return v


#: The highest target speed, in units of the motor's synchronous speed ``omega0`` (the drive's range).
MAX_SPEED = 2.0


def check_target_speed(value: Any, params: CraneParams | None = None) -> float | None:
    """``None`` or a positive finite target speed [rad/s] of at most ``MAX_SPEED omega0`` (of
    ``params``, when given); else ``ValueError``."""
    if value is None:
        return None
    w = positive("target_speed", value)
    if params is not None and w > MAX_SPEED * params.omega0:
        raise ValueError(
            f"target_speed must be at most {MAX_SPEED:g} omega0 = {MAX_SPEED * params.omega0:.4g} rad/s "
            f"(the drive's speed range), got {value!r}"
        )
    return w


def episode_setup(
    options: Mapping[str, Any] | None,
    base: CraneParams,
    target_speed: float | None,
    ranges: Mapping[str, tuple[float, float]] | None,
    rng: np.random.Generator,
    task: Task = START,
) -> tuple[CraneParams, float, float]:
    """Parameters, reference speed and target angle of one episode, from the env's configuration
    and ``reset`` options.

    Randomised fields (``ranges`` not ``None``) are drawn uniformly with ``rng`` in the ranges'
    order; CraneParams fields in ``options`` override both the base and the drawn values;
    ``options["param_ranges"]`` updates the ranges for this reset; ``options["target_speed"]``
    the target (``None``: the episode's ``omega*``); the task's own keys (the move's
    ``target_angle``) its target angle (:meth:`~crane_env.tasks.base.Task.episode_angle`, drawn
    with ``rng`` after the parameters).

    Raises:
        ValueError: for an unknown option, a bad value, or ``param_ranges`` without randomisation.
    """
    options = {} if options is None else options
    if not isinstance(options, Mapping):
        raise ValueError(f"options must be a dict or None, got {options!r}")
    unknown = sorted(set(options) - set(_FIELDS) - set(OPTION_KEYS) - set(task.option_keys))
    if unknown:
        raise ValueError(
            f"unknown reset option(s) {', '.join(map(repr, unknown))}; "
            f"allowed: CraneParams fields, {', '.join(OPTION_KEYS + task.option_keys)}"
        )
    changes: dict[str, float] = {}
    if "param_ranges" in options:
        if ranges is None:
            raise ValueError(
                "options['param_ranges'] needs a randomised env (randomize=True, SlewCraneRandom-v0)"
            )
        ranges = merge_param_ranges(ranges, options["param_ranges"])
        check_param_ranges(base, ranges)
    if ranges is not None:
        for name, (lo, hi) in ranges.items():
            changes[name] = float(rng.uniform(lo, hi))
    changes.update({k: v for k, v in options.items() if k in _FIELDS})
    params = base.replace(**changes) if changes else base
    if "target_speed" in options:
        target_speed = check_target_speed(options["target_speed"], params)
    elif target_speed is not None and target_speed > MAX_SPEED * params.omega0:  # (a drawn omega0)
        check_target_speed(target_speed, params)
    theta = task.episode_angle(options, rng)
    return params, params.omega_star if target_speed is None else target_speed, theta


#: The second word of the noise generator's seed (its own stream of the reset's seed).
NOISE_STREAM = 0x5E5305

#: The ``reset`` option that starts the episode from a given plant state instead of rest (eq. 17).
INITIAL_STATE = "initial_state"


def initial_state_value(value: Any) -> np.ndarray:
    """``options["initial_state"]`` as a float64 state ``(9,)`` (``alpha, beta, phi, psi``, their
    rates, ``M``: :mod:`crane_env.dynamics`); ``ValueError`` for a wrong shape or a non-finite entry."""
    try:
        x = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"options['{INITIAL_STATE}'] must be {N_STATE} numbers (the plant state), got {value!r}"
        ) from None
    if x.shape != (N_STATE,):
        raise ValueError(f"options['{INITIAL_STATE}'] must have shape ({N_STATE},), got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError(f"options['{INITIAL_STATE}'] must be finite, got {x.tolist()}")
    return x


def start_states_value(value: Any) -> np.ndarray:
    """The ``start_states`` argument as a read-only float64 array ``(K, 9)`` of finite plant states."""
    try:
        x = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"start_states must be an array of plant states (K, {N_STATE}), got {value!r}"
        ) from None
    if x.ndim != 2 or x.shape[1] != N_STATE or len(x) == 0:
        raise ValueError(f"start_states must have shape (K, {N_STATE}) with K >= 1, got shape {x.shape}")
    if not np.isfinite(x).all():
        raise ValueError("start_states must be finite")
    x.setflags(write=False)
    return x


def action_value(action: Any) -> float:
    """The one action entry as a float clipped to ``[-1, 1]``.

    Raises:
        ValueError: if the action is not of shape ``(1,)`` or is NaN or infinite.
    """
    if type(action) is np.ndarray and action.shape == (1,) and action.dtype.kind == "f":
        v = action.item()
        if -1.0 <= v <= 1.0:  # (the usual action: finite, nothing to clip; NaN fails the test)
            return v
    else:
        arr = real_array(action, "action", "(1,)")
        if arr.shape != (1,):
            raise ValueError(f"action must have shape (1,), got shape {arr.shape}")
        v = float(arr[0])
    if not math.isfinite(v):
        raise ValueError(f"action must be finite, got {action!r}")
    return -1.0 if v < -1.0 else (1.0 if v > 1.0 else v)


def actions_into(actions: Any, n: int, out: np.ndarray) -> None:
    """The actions ``(n, 1)`` of ``n`` envs clipped to ``[-1, 1]`` into ``out`` ``(n,)``
    (:func:`crane_env.core.kernels.clip_unit`).

    Raises:
        ValueError: if the actions are not real numbers of shape ``(n, 1)``, or one is NaN or infinite.
    """
    a = actions
    if not (type(a) is np.ndarray and a.dtype.char in "fd" and a.dtype.isnative):  # (clip_unit's types)
        a = real_array(actions, "actions", f"({n}, 1)")
    if a.shape != (n, 1):
        raise ValueError(f"actions must have shape ({n}, 1), got shape {a.shape}")
    if not kernels.clip_unit(a.reshape(n), out):
        raise ValueError(f"actions must be finite; envs {np.flatnonzero(~np.isfinite(a)).tolist()} are not")


class Episodes:
    """The current episodes of ``n`` envs: the one definition of an episode's start, which both shells
    use (the single env with ``n = 1``, the vector env with its ``n``).

    A start has three phases, in this order (the order of the draws from the env's generator):
    :meth:`plants` (the parameters and the target angle of each episode), :meth:`start_states`
    (the envs that start from a drawn state of ``start_states`` rather than the task's start, and
    the plant of that state's demonstration), :meth:`sense` (the sensors' plants and the informed
    envs' plant measurement, drawn with the sensors' own generator :attr:`noise`).

    Attributes:
        config: the :class:`~crane_env.core.config.EnvConfig` of the env.
        bases: each env's base parameters (the config's, or a vector env's per-env list).
        shareable: whether every env runs one plant (no draws, no per-env or demonstration plants):
            one parameter set for all, an angle per env.
        theta: each env's target angle [rad] (0 for the tasks without one).
        courses: each env's signals' course (:meth:`~crane_env.tasks.base.Task.start_signals`), for
            tasks with signals.
        horizons: each env's episode length [control steps]: the config's, or the task's for the
            course (:meth:`~crane_env.tasks.base.Task.episode_steps`).
        measured: each env's measured plant (informed envs), else ``None``.
        plant_obs: each env's measured-plant observation entries ``(n, 5)`` (``(n, 0)`` if blind).
        sensors: the :class:`~crane_env.sensors.Sensors` of the ``n`` envs, ``None`` for ideal ones.
        noise: the generator of the sensors' noise and the plant measurement.
    """

    def __init__(self, config: Any, n: int, bases: list[CraneParams] | None = None) -> None:
        self.config = config
        self.bases = bases or [config.params] * n
        self.shareable = bases is None and not config.randomize and config.start_plants is None
        self.theta = np.zeros(n)
        self.courses: list[Any] = [None] * n  # the signals' course of each env's episode (tasks with signals)
        self.horizons = np.full(n, config.n_steps, dtype=np.int64)  # each episode's length [steps]
        self.measured: list[CraneParams | None] = [None] * n
        self.plant_obs = np.zeros((n, len(PLANT_ENTRIES) if config.informed else 0), np.float32)
        n_rows, extra = config.sensor_rows()
        self.sensors = None if config.sensors.ideal else Sensors(config.sensors, n, config.dt, n_rows, extra)
        self.noise: np.random.Generator | None = None

    def seed(self, seed: int | None) -> None:
        """The sensors' generator after ``reset(seed=seed)``
        (:meth:`~crane_env.core.config.EnvConfig.noise_generator`)."""
        self.noise = self.config.noise_generator(seed, self.noise)

    def plants(
        self, idx: np.ndarray, options: Mapping[str, Any] | None, rng: np.random.Generator
    ) -> list[Any]:
        """The maps (:class:`~crane_env.core.maps.TaskMaps`) of new episodes of envs ``idx``, one per env,
        their target angles (written to :attr:`theta`) and their signals' courses (:attr:`courses`),
        from ``options`` and draws with ``rng`` (:func:`episode_setup`, then
        :meth:`~crane_env.tasks.base.Task.start_signals`)."""
        cfg, task = self.config, self.config.task
        if self.shareable:
            p, w, theta = episode_setup(options, cfg.params, cfg.target_speed, None, rng, task)
            self.theta[idx[:1]] = theta
            if len(idx) > 1 and task.target_position:  # each env its own target angle
                self.theta[idx[1:]] = [task.episode_angle(options or {}, rng) for _ in idx[1:]]
            maps = [cfg.maps(p, w)] * len(idx)
        else:
            maps = []
            for i in idx.tolist():
                p, w, self.theta[i] = episode_setup(
                    options, self.bases[i], cfg.target_speed, cfg.param_ranges, rng, task
                )
                maps.append(cfg.maps(p, w))
        if task.signal_names:  # (after the plants and targets: the draws of tasks without signals unchanged)
            for i in idx.tolist():
                self.courses[i] = course = task.start_signals(options or {}, rng, cfg.dt)
                n = task.episode_steps(course)
                if n is not None and n > cfg.n_steps:
                    raise ValueError(
                        f"the episode's signals last {n * cfg.dt:g} s, longer than episode_seconds="
                        f"{cfg.episode_seconds:g} s: pass a longer episode_seconds"
                    )
                self.horizons[i] = cfg.n_steps if n is None else n
        return maps

    def signal_rows(self, y: Any, idx: Any, k: Any, xp: Any) -> list[Any]:
        """The task's signal rows (:meth:`~crane_env.tasks.base.Task.signal_rows`) of envs ``idx`` after
        ``k`` control steps of their episodes, given their outputs ``y``: one env's floats
        (``xp=SCALAR``, ``idx`` an int) or rows of the envs ``idx`` (``xp=ROWS``, ``k`` per env)."""
        task = self.config.task
        if isinstance(idx, (int, np.integer)):
            return task.signal_rows(y, task.signals(self.courses[idx], int(k)), xp)
        values = [task.signals(self.courses[i], int(j)) for i, j in zip(idx, k, strict=True)]
        return task.signal_rows(y, np.array(values, dtype=np.float64).T, xp)

    def start_states(self, maps: list[Any], rng: np.random.Generator) -> list[tuple[int, np.ndarray, Any]]:
        """The new episodes (of :meth:`plants`' ``maps``) that start from a drawn state of ``start_states``:
        ``(position in maps, the state in the task frame, the maps it runs: its demonstration's plant
        or the episode's)``, drawn with ``rng`` (none without ``start_states``)."""
        cfg = self.config
        if cfg.start_states is None:
            return []
        drawn = []
        for j, m in enumerate(maps):
            start = cfg.draw_start(rng)
            if start is not None:
                x, plant = start
                drawn.append((j, x, m if plant is None else cfg.maps(plant, m.target_speed)))
        return drawn

    def sense(self, idx: np.ndarray, maps: list[Any]) -> None:
        """Start the sensing of new episodes of envs ``idx`` running ``maps``: the sensors' noise scales
        (their plants) and, when informed, the measured plants (:func:`~crane_env.sensors.measure_plant`)."""
        cfg = self.config
        if self.sensors is None and not cfg.informed:
            return
        self.noise = cfg.noise_generator(None, self.noise)
        params = [m.params for m in maps]
        if self.sensors is not None:
            self.sensors.set_plants(idx, params, np.array([m.target_speed for m in maps]))
        if cfg.informed:
            for i, p in zip(idx.tolist(), params, strict=True):
                self.measured[i] = measure_plant(p, self.noise, cfg.sensors, design=self.bases[i])
                self.plant_obs[i] = plant_entries(self.measured[i])

    def sensed(self, idx: np.ndarray, R: np.ndarray, start: bool = False) -> np.ndarray:
        """What the sensors of envs ``idx`` report of their true output rows ``R`` ``(rows, len(idx))``
        (``start``: the first reading of an episode), or ``R`` itself for ideal sensors."""
        if self.sensors is None:
            return R
        if start:
            return self.sensors.reset(idx, R, self.noise)
        return self.sensors.step(R, self.noise)
