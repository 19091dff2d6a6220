"""Manual mode (spec §10): the operator drives with a speed set-point, the controller damps the sway.

The task of ``SlewCraneManual-v0``. The operator's set-point ``w_op(t)`` is piecewise constant: a
:class:`Profile` of segments ``(duration, level)``, levels in units of the reference speed ``w``
(``omega*``). Start: rest (eq. 17). Within a segment the crane is usable when ``|beta' - w_op| <= 2 %
w`` and ``|d_g|, |d_p| <= 5 cm``; a segment's ``settle_time`` is the time from its start until the
crane is usable to the segment's end (none if it is not usable at the segment's last sample). The
segment's limit is the LP from the steady state at the previous level to the steady state at the
new one (:func:`crane_env.limit.segment_limit`): by the model's linearity the start-up's LP to the
speed ``(b - a) w`` on the way up, the stop's from ``(a - b) w`` on the way down.

# The env card (``SlewCraneManual-v0``)

Follow an operator's speed set-point with a slewing jib crane and leave its double-pendulum load
still after every change.

## Description

The plant of ``SlewCrane-v1`` (eq. 16 with the torque-controlled drive, RK4 over each control period)
with manual mode as the task (spec §10): an operator asks for a speed ``w_op`` in ``[0, omega*]``,
held for 8-15 s, then another, five times; after each change bring the crane to the new speed as
fast as possible with the gripper and the payload hanging still. The controller sees the current
set-point only, never the next.

## Action Space

As ``SlewCrane-v1``: ``Box(-1, 1, (1,), float32)``, ``M_cmd = a * M_max`` held for ``dt``;
out-of-range actions are clipped, NaN/inf or wrongly shaped ones raise ``ValueError``.

## Observation Space

``Box(-high, high, (14,), float32)``: ``SlewCrane-v1``'s eleven entries with the speed errors
measured from rest (``speed_error = beta'/w``, ``motor_speed_error = alpha'/w``, ``speed_zoom =
tanh((beta'/w)/0.02)``), then the operator's set-point:

| idx | name                 | definition                          | bounds |
|-----|----------------------|-------------------------------------|--------|
| 11  | set_point            | ``w_op / w``                        | +-2    |
| 12  | set_point_error      | ``(beta' - w_op) / w``              | +-5    |
| 13  | set_point_error_zoom | ``tanh((beta' - w_op) / (0.02 w))`` | +-1    |

## Rewards

The aligned reward of spec §11 (:mod:`crane_env.core.account`) with each segment in place of the
episode: a step that starts outside the segment's usable band costs ``dt``; a potential (the same as
``SlewCrane-v1``'s, with the speed error to the set-point) shapes it and is 0 at every segment's start;
at each segment's end the segment is settled: usable at its last sample, it has cost exactly its
``settle_time``; not usable, the time it spent outside the band plus its duration. So the return is
``-sum(settle_time)`` when every segment settles, and a segment that never settles costs more than
any that does. An episode cut short (the sway limit, a non-finite state) is charged as if the rest
stayed outside the band and never settled.

## Starting State

Rest (eq. 17). The profile: five segments, each 8-15 s (uniform, whole control steps), each level
drawn uniformly from ``{0, 0.25, 0.5, 0.75, 1}`` without repeating the previous one; the first is not
0 (the crane is at rest). Drawn with ``np_random`` after the plant; or fixed, for every episode by
the ``profile`` argument, for one episode by ``reset(options={"profile": [(duration_s, level), ...]})``
(durations of at least 5 s, levels in ``[0, 1]``, none equal to the one before, the first not 0).

## Episode End

Truncated at the profile's end (40-75 s; at most ``episode_seconds``, 75 s); terminated by the sway
limit (``|nu1|`` or ``|nu|`` > 0.5 rad) or a non-finite state. There is no overspeed trip.

## Info

As ``SlewCrane-v1``; at the episode's end ``info["yardsticks"]`` holds the shared yardsticks and
``settled_fraction`` (the segments settled), ``settle_time_median``, ``settle_time_max`` [s] (inf if a
segment never settled) and ``residual_sway`` [m] (the largest ``|d_g|``, ``|d_p|`` over any segment's
last second). With ``limit`` (on by default for the nominal plant) the info adds ``limit_s`` (the sum of
the segments' limits), ``ratio`` (``sum(settle_time) / limit_s``, inf if a segment never settled),
``settle_ratio_median`` and ``settle_ratio_p90`` (``settle_time / limit`` over the segments, a segment
never settled counting as infinitely slow). ``env.unwrapped.course`` is the episode's :class:`Profile`.

## Arguments

```python
import gymnasium as gym, crane_env
env = gym.make("SlewCraneManual-v0")
env = gym.make("SlewCraneManual-v0", profile=[(10, 1.0), (10, 0.5), (10, 0.0)])
obs, info = env.reset(options={"profile": [(12, 0.75), (8, 0.25)]})
envs = gym.make_vec("SlewCraneManual-v0", num_envs=256, vectorization_mode="vector_entry_point")
```

Those of :class:`~crane_env.env.SlewCraneEnv`, and ``profile`` (a fixed profile), ``n_segments`` (5),
``duration_range`` ((8, 15) s), ``levels`` ((0, 0.25, 0.5, 0.75, 1)): the drawn profiles.
``SlewCraneManualRandom-v0`` draws the plant as ``SlewCraneRandom-v1``; ``SlewCraneManualInformed-v0``
adds the measured plant to the observation.

## Version History

* v0: initial version (the aligned reward of spec §11 from the start).
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, ClassVar

import numpy as np

from .. import dynamics as dyn
from ..metrics import OFFSET_TOL, SPEED_TOL, percentile
from ..params import CraneParams
from .base import SPEED_ROW, VCM_ROW, ObsEntry, Task, TaskRows, rigid_inertia

#: The key of ``reset(options=...)`` (and the constructor argument) that gives the profile.
PROFILE = "profile"
#: The shortest segment a given profile may have [s] (spec §10).
MIN_SEGMENT_SECONDS = 5.0
#: The drawn profiles (spec §10): segments, their duration range [s] and the levels.
DEFAULT_SEGMENTS = 5
DEFAULT_DURATIONS = (8.0, 15.0)
DEFAULT_LEVELS = (0.0, 0.25, 0.5, 0.75, 1.0)
#: The residual sway of a segment is read over its last second [s] (spec §10).
SEGMENT_TAIL = 1.0


@dataclass(frozen=True)
class Profile:
    """An operator's set-point profile on the control grid: segment ``i`` lasts ``steps[i]`` control
    periods of ``dt`` at the level ``levels[i]`` (units of ``w``). The set-point is right-continuous:
    the sample at a segment's start belongs to it."""

    steps: tuple[int, ...]
    levels: tuple[float, ...]
    dt: float

    def __post_init__(self) -> None:
        starts = np.concatenate([[0], np.cumsum(self.steps)]).astype(np.int64)
        object.__setattr__(self, "starts", tuple(starts.tolist()))
        per_step = np.repeat(np.array(self.levels, dtype=np.float64), self.steps)
        object.__setattr__(self, "_per_step", np.append(per_step, self.levels[-1]).tolist())
        ends = set(starts[1:].tolist())
        object.__setattr__(self, "_ends", ends)

    starts: tuple[int, ...] = field(init=False, repr=False, compare=False)
    _per_step: list[float] = field(init=False, repr=False, compare=False)
    _ends: set[int] = field(init=False, repr=False, compare=False)

    @property
    def n_steps(self) -> int:
        """The profile's length [control steps]."""
        return self.starts[-1]

    @property
    def seconds(self) -> float:
        """The profile's length [s]."""
        return self.n_steps * self.dt

    def level(self, k: int) -> float:
        """The set-point after ``k`` control steps (the last level from the profile's end on)."""
        return self._per_step[k] if k < len(self._per_step) else self.levels[-1]

    def ends(self, k: int) -> bool:
        """Whether a segment ends at step ``k`` (a new one starts, or the profile ends)."""
        return k in self._ends

    def level_at(self, t: np.ndarray) -> np.ndarray:
        """The set-point at the times ``t`` [s] (right-continuous; the last level past the end)."""
        k = np.floor(np.asarray(t, dtype=np.float64) / self.dt + 1e-9).astype(np.int64)
        idx = np.searchsorted(np.array(self.starts[1:-1]), k, side="right")
        return np.array(self.levels)[idx]

    def transitions(self) -> list[tuple[float, float]]:
        """Each segment's ``(level_from, level_to)``: from rest (0) into the first."""
        return list(zip((0.0, *self.levels[:-1]), self.levels, strict=True))

    def pairs(self) -> list[tuple[float, float]]:
        """The profile as ``(duration_s, level)`` pairs."""
        return [(n * self.dt, lv) for n, lv in zip(self.steps, self.levels, strict=True)]

    def segment_of(self, k: int) -> int:
        """The segment that holds sample ``k``."""
        return min(bisect_right(self.starts, k) - 1, len(self.steps) - 1)


def profile_value(value: Any, dt: float, what: str = PROFILE) -> Profile:
    """``(duration_s, level)`` pairs as a :class:`Profile` on the control grid ``dt``: durations of at
    least 5 s (rounded to whole control steps), finite levels in ``[0, 1]``, none equal to the one
    before and the first not 0 (the start is rest); else ``ValueError`` naming ``what``."""
    if isinstance(value, Profile):
        value = value.pairs()
    if isinstance(value, (str, bytes)) or not isinstance(value, Sequence) or not len(value):
        raise ValueError(f"{what} must be a non-empty list of (duration_s, level) pairs, got {value!r}")
    steps, levels = [], []
    for i, pair in enumerate(value):
        try:
            d, lv = (float(v) for v in pair)
            if isinstance(pair, (str, bytes)):
                raise TypeError
        except (TypeError, ValueError):
            raise ValueError(
                f"{what}[{i}] must be a (duration_s, level) pair of numbers, got {pair!r}"
            ) from None
        if not (math.isfinite(d) and d >= MIN_SEGMENT_SECONDS - 1e-9):
            raise ValueError(f"{what}[{i}]: a segment lasts at least {MIN_SEGMENT_SECONDS:g} s, got {d!r}")
        if not (math.isfinite(lv) and 0.0 <= lv <= 1.0):
            raise ValueError(f"{what}[{i}]: the level must be in [0, 1] (units of omega*), got {lv!r}")
        previous = levels[-1] if levels else 0.0
        if lv == previous:
            said = "the one before" if levels else "the start's (rest: 0)"
            raise ValueError(f"{what}[{i}]: the level {lv:g} repeats {said}")
        steps.append(max(1, round(d / dt)))
        levels.append(lv)
    return Profile(tuple(steps), tuple(levels), dt)


def draw_profile(
    rng: np.random.Generator,
    dt: float,
    segments: int = DEFAULT_SEGMENTS,
    durations: tuple[float, float] = DEFAULT_DURATIONS,
    levels: tuple[float, ...] = DEFAULT_LEVELS,
) -> Profile:
    """A profile of spec §10 drawn with ``rng``: ``segments`` segments of uniform durations in
    ``durations`` [s] (rounded to whole control steps), each level uniform among ``levels`` but the
    previous one (the first: but 0, the start's rest)."""
    steps, chosen, previous = [], [], 0.0
    for _ in range(segments):
        d = float(rng.uniform(*durations))
        options = [lv for lv in levels if lv != previous]
        previous = float(options[int(rng.integers(len(options)))])
        steps.append(max(1, round(d / dt)))
        chosen.append(previous)
    return Profile(tuple(steps), tuple(chosen), dt)


def segment_table(rollout, p: CraneParams, w: float, profile: Profile) -> list[dict[str, float]]:
    """Per segment of an absolute rollout: ``level_from``, ``level_to``, ``start_s``, ``end_s``,
    ``settle_time_s`` (NaN if not usable at the segment's last sample) and ``residual_sway_m`` (the
    largest ``|d_g|``, ``|d_p|`` over the segment's last second). A segment's samples are those in
    ``[start, end)``; the set-point is right-continuous."""
    r = rollout
    t = np.asarray(r.t, dtype=np.float64)
    ok = np.abs(r.beta_d - w * profile.level_at(t)) <= SPEED_TOL * w
    ok &= (np.abs(r.d_g) <= OFFSET_TOL) & (np.abs(r.d_p) <= OFFSET_TOL)
    offset = np.maximum(np.abs(r.d_g), np.abs(r.d_p))
    rows = []
    for i, (a, b) in enumerate(profile.transitions()):
        t0, t1 = profile.starts[i] * profile.dt, profile.starts[i + 1] * profile.dt
        inside = (t >= t0 - 1e-9) & (t < t1 - 1e-9)
        ts, oks = t[inside], ok[inside]
        if not len(ts) or t[-1] < t1 - 1e-9:  # (the episode ended before this segment did)
            settle = math.nan
        elif not oks[-1]:
            settle = math.nan
        else:
            out = np.flatnonzero(~oks)
            settle = 0.0 if not len(out) else float(ts[out[-1] + 1] - t0)
        tail = inside & (t >= t1 - SEGMENT_TAIL - 1e-9)
        residual = float(offset[tail].max()) if tail.any() else math.nan
        rows.append(
            {
                "level_from": a,
                "level_to": b,
                "start_s": t0,
                "end_s": t1,
                "settle_time_s": settle,
                "residual_sway_m": residual,
            }
        )
    return rows


@dataclass(frozen=True)
class ManualTask(Task):
    """Manual mode: follow the operator's set-point profile and damp the sway (spec §10).

    Args:
        profile: a fixed profile for every episode (``(duration_s, level)`` pairs); ``None`` draws one
            per episode (``reset(options={"profile": ...})`` fixes one episode's).
        n_segments: the drawn profiles' number of segments (5).
        duration_range: the drawn segments' duration range [s] ((8, 15)).
        levels: the levels the drawn profiles choose from (units of ``w``).
    """

    profile: Any = None
    n_segments: int = DEFAULT_SEGMENTS
    duration_range: tuple[float, float] = DEFAULT_DURATIONS
    levels: tuple[float, ...] = DEFAULT_LEVELS
    #: The episode's profile (:meth:`for_episode`: the yardsticks of one episode), else ``None``.
    course: Profile | None = field(default=None, compare=False, repr=False)

    name: ClassVar[str] = "manual"
    env_id: ClassVar[str] = "SlewCraneManual-v0"
    final_speed: ClassVar[float] = 0.0
    episode_seconds: ClassVar[float] = 75.0
    option_keys: ClassVar[tuple[str, ...]] = (PROFILE,)
    signal_names: ClassVar[tuple[str, ...]] = ("set_point", "segment_end", "horizon")
    #: signal rows: the set-point, the speed error to it (units of w, then of the 2 % band), the segment's
    #: end flag, the episode's length [steps], the centre-of-momentum speed's error to the set-point
    extra_obs: ClassVar[tuple[ObsEntry, ...]] = (
        ObsEntry("set_point", 2.0, False, "w_op / w", row=0),
        ObsEntry("set_point_error", 5.0, False, "(beta' - w_op) / w", row=1),
        ObsEntry("set_point_error_zoom", 1.0, True, "tanh((beta' - w_op) / (0.02 w))", row=2),
    )
    rows: ClassVar[TaskRows] = TaskRows(position_lin=5, speed_band=2, segment_end=3, horizon=4)
    reported_only: ClassVar[tuple[str, ...]] = (
        "time_to_usable",
        "energy",
        "settled_fraction",
    )  # (higher is better)
    report_units: ClassVar[dict[str, str]] = {
        "settled_fraction": "-",
        "settle_time_median": "s",
        "settle_time_max": "s",
        "residual_sway": "m",
    }
    report_first: ClassVar[bool] = True
    tail: ClassVar[float | None] = SEGMENT_TAIL

    def __post_init__(self) -> None:
        if self.profile is not None:
            checked = profile_value(
                self.profile, 1.0e-3, "profile"
            )  # (checked here; put on the grid per env)
            object.__setattr__(self, "profile", tuple(checked.pairs()))
        n = self.n_segments
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"n_segments must be a positive integer, got {n!r}")
        try:
            lo, hi = (float(v) for v in self.duration_range)
        except (TypeError, ValueError):
            raise ValueError(
                f"duration_range must be (low, high) in seconds, got {self.duration_range!r}"
            ) from None
        if not (math.isfinite(hi) and MIN_SEGMENT_SECONDS <= lo <= hi):
            raise ValueError(
                f"duration_range must be finite with {MIN_SEGMENT_SECONDS:g} <= low <= high, "
                f"got {self.duration_range!r}"
            )
        object.__setattr__(self, "duration_range", (lo, hi))
        lv = tuple(float(v) for v in self.levels)
        if len(set(lv)) < 2 or not all(0.0 <= v <= 1.0 for v in lv) or not any(v > 0 for v in lv):
            raise ValueError(
                f"levels must be two or more distinct numbers in [0, 1], one above 0, got {self.levels!r}"
            )
        object.__setattr__(self, "levels", lv)

    @classmethod
    def env_versions(cls) -> dict[str, dict[str, Any]]:
        return {"v0": {}}  # (a new env: its v0 has the aligned reward)

    @classmethod
    def random_env_id(cls) -> str:
        return "SlewCraneManualRandom-v0"

    @classmethod
    def informed_env_id(cls) -> str:
        return "SlewCraneManualInformed-v0"

    # ------------------------------------------------------------------ the episode
    def start_signals(self, options: Mapping[str, Any], rng: np.random.Generator, dt: float) -> Profile:
        if options.get(PROFILE) is not None:
            return profile_value(options[PROFILE], dt, f"options['{PROFILE}']")
        if self.profile is not None:
            return profile_value(self.profile, dt)
        return draw_profile(rng, dt, self.n_segments, self.duration_range, self.levels)

    def signals(self, course: Profile, k: int) -> tuple[float, ...]:
        return course.level(k), 1.0 if course.ends(k) else 0.0, float(course.n_steps)

    def signal_rows(self, y: Any, s: Any, xp: Any) -> list[Any]:
        level = s[0]
        e = y[SPEED_ROW] - level  # (the speed error row is beta'/w: final_speed 0)
        return [level, e, e * (1.0 / SPEED_TOL), s[1], s[2], y[VCM_ROW] - level]

    def episode_steps(self, course: Profile) -> int:
        return course.n_steps

    def for_episode(self, course: Any) -> ManualTask:
        return self if course is None else replace(self, course=course)

    def initial_state(self, p: CraneParams, w: float, theta: float = 0.0) -> np.ndarray:
        return dyn.initial_state(p, "torque")  # eq. 17

    # ------------------------------------------------------------------ yardsticks
    def _course(self) -> Profile:
        if self.course is None:
            raise ValueError("the manual task's yardsticks need the episode's profile (Task.for_episode)")
        return self.course

    def band(self, rollout, p, w, theta):
        r = rollout
        level = self._course().level_at(r.t)
        if np.ndim(r.beta_d) > 1:
            level = level[:, None]
        return r.beta_d - w * level, [r.d_g, r.d_p]

    def report(self, rollout, p, w, theta):
        table = self.segments(rollout, p, w, theta)
        settle = np.array([row["settle_time_s"] for row in table])
        settled = np.isfinite(settle)
        slow = np.where(settled, settle, np.inf)
        return {
            "settled_fraction": np.float64(settled.mean()),
            "settle_time_median": np.float64(percentile(slow, 50.0)),
            "settle_time_max": np.float64(slow.max()),
            "residual_sway": np.float64(np.nanmax([row["residual_sway_m"] for row in table] + [0.0])),
        }

    def segments(self, rollout, p, w, theta):
        return segment_table(rollout, p, w, self._course())

    def min_time(self, p, w, theta, torque):
        return rigid_inertia(p) * w / (torque - p.M0)  # the whole range 0 -> w, as the start-up

    def horizon(self, p, w, theta):
        return self.episode_seconds
