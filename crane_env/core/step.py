"""What one control step yields besides the plant's next state, written once for both shells.

Every definition here reads the step's outputs ``y`` (:func:`~crane_env.core.layout.outputs`:
a list of python floats for one env with :data:`~crane_env.core.ops.SCALAR`, rows ``(k, N)`` for
``N`` envs with :data:`~crane_env.core.ops.ROWS`), so that the single env
(:class:`~crane_env.env.SlewCraneEnv`) and the vector env (:class:`~crane_env.vector_env.SlewCraneVectorEnv`)
evaluate the same formulas:

* :func:`~crane_env.core.observation.observe`: the observation (its own module), from the
  outputs as the sensors report them;
* :func:`~crane_env.core.reward.reward`: the reward (its own module);
* :func:`band_rows`: the usable band's rows (spec §4, §8) (the reward's usable bonus and the
  aligned reward's account read them);
* :func:`sway_exceeded`, :func:`tripped`: the terminations (the small-angle model's limit, the
  move's overspeed trip; a non-finite state is the third);
* :func:`step_info`: the physical quantities of every step's info (:data:`INFO_KEYS`);
* :func:`gap_info`: an episode's LP limit and its ratio, in its last step's info (spec §11).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..metrics import OFFSET_TOL, percentile
from ..tasks import Task
from . import kernels
from .layout import N_OUT, O_M, O_MC, O_SPEED, O_ZG, O_ZP, O_ZS
from .ops import SCALAR

#: Keys of every step's info, in order (:func:`step_info`).
INFO_KEYS = ("d_g", "d_p", "M", "Mc", "crane_speed", "time", "sway_limit", "non_finite")
#: The output rows :func:`step_info` reads are among the first ``INFO_ROWS``.
INFO_ROWS = 1 + max(O_ZG, O_ZP, O_M, O_MC, O_SPEED)


def band_rows(task: Task, yardstick: bool = False) -> tuple[int, ...]:
    """The output rows of the usable band of ``task`` (spec §4, §8), whose largest ``|.|`` is ``<= 1``
    inside it: ``|z_s|`` (the speed error over 2 % of ``w``; the task's ``speed_band`` row if it has
    one), ``|z_g|``, ``|z_p|`` (the offsets over 5 cm) and the task's band rows (the move's distances
    to the target over 5 cm). ``yardstick``: exactly the band of the task's ``time_to_usable``
    (:func:`crane_env.metrics.in_band` of its :meth:`~crane_env.tasks.base.Task.band`: the move's
    holds no offsets); else the ``v0`` reward's usable bonus (always the offsets too). The compiled
    step reads them (:func:`crane_env.core.kernels.largest_abs`)."""
    speed = O_ZS if task.rows.speed_band is None else N_OUT + task.rows.speed_band
    offsets = (O_ZG, O_ZP) if not yardstick or task.rows.offsets_usable else ()
    return (speed, *offsets, *(N_OUT + i for i in task.rows.bands))


def gap_info(
    time_to_usable: float, params: Any, task: Task, w: float, theta: float, cfg: Any, segments: Any = None
) -> dict[str, Any]:
    """The optimality gap of one finished episode (spec §11): ``limit_s``, its LP limit [s] (the
    shortest zero-residual plan of its plant, task, speed and target, :func:`crane_env.limit.episode_limit`;
    cached, a first call per plant and target costs an LP: ``docs/tasks.md``), and ``ratio``,
    ``time_to_usable / limit_s`` (``inf`` when never usable), as numpy scalars; ``cfg``: the env's
    :class:`~crane_env.core.config.EnvConfig` (its ``dt`` and ``n_substeps``).

    An episode of segments (``segments``: :meth:`~crane_env.tasks.base.Task.segments`, manual mode,
    spec §10): ``limit_s`` the sum of the segments' limits (:func:`crane_env.limit.segment_limit`),
    ``ratio`` the sum of their settle times over it, and ``settle_ratio_median``, ``settle_ratio_p90``
    of ``settle_time / limit`` over the segments (``inf`` for one never settled, NaN for one cut short)."""
    # (SciPy's optimize: loaded by the first episode that reports it)
    from ..limit import episode_limit, segment_limit

    if segments is None:
        limit = episode_limit(params, task, w, theta, dt=cfg.dt, n_sub=cfg.n_substeps)
        return {"limit_s": np.float64(limit), "ratio": np.float64(time_to_usable / limit)}
    limits = np.array(
        [
            segment_limit(params, s["level_from"], s["level_to"], w, dt=cfg.dt, n_sub=cfg.n_substeps)
            for s in segments
        ]
    )
    settle = np.array([s["settle_time_s"] for s in segments])
    ratios = np.where(np.isnan(settle), np.inf, settle) / limits
    return {
        "limit_s": np.float64(limits.sum()),
        "ratio": np.float64(ratios.dot(limits) / limits.sum()),
        "settle_ratio_median": np.float64(percentile(ratios, 50.0)),
        "settle_ratio_p90": np.float64(percentile(ratios, 90.0)),
    }


#: The keys :func:`gap_info` reports for an episode, of one segment and of several.
GAP_KEYS = ("limit_s", "ratio")
SEGMENT_GAP_KEYS = (*GAP_KEYS, "settle_ratio_median", "settle_ratio_p90")


def gap_rows(
    time_to_usable: np.ndarray,
    idx: np.ndarray,
    maps: Any,
    theta: np.ndarray,
    task: Task,
    cfg: Any,
    segments: Any = None,
):
    """:func:`gap_info` of the finished envs ``idx`` of a vector env (their maps ``maps[i]``, target
    angles ``theta[i]``; ``segments[i]`` their segments for an episode of segments): arrays of all envs,
    0 and masked out (``_limit_s``, ...) for the others."""
    n = len(time_to_usable)
    keys = GAP_KEYS if segments is None else SEGMENT_GAP_KEYS
    gap = {k: np.zeros(n) for k in keys}
    for i in idx.tolist():
        m = maps[i]
        segs = None if segments is None else segments[i]
        for k, v in gap_info(time_to_usable[i], m.params, task, m.target_speed, theta[i], cfg, segs).items():
            gap[k][i] = v
    mask = np.zeros(n, dtype=bool)
    mask[idx] = True
    return {**gap, **{"_" + k: mask.copy() for k in keys}}


def sway_exceeded(y: Any) -> Any:
    """Whether ``|nu1|`` or ``|nu|`` is past :data:`~crane_env.core.layout.SWAY_LIMIT` (the small-angle
    model no longer holds: the episode ends), of one env's outputs ``y`` (a bool) or of rows ``(k, N)``
    (one per env; :func:`crane_env.core.kernels.sway`)."""
    return kernels.sway(np.asarray(y, dtype=np.float64))


def tripped(y: Any, level: float | None) -> Any:
    """Whether the speed error is past the task's overspeed trip ``level`` (``None``: no trip, ``False``)."""
    return False if level is None else y[O_SPEED] > level


def step_info(
    y: Any, m_max: Any, w: Any, final_speed: float, t: Any, sway: Any, non_finite: Any, xp: Any = SCALAR
) -> dict[str, Any]:
    """The step's physical quantities (keys :data:`INFO_KEYS`) from its outputs ``y``: ``d_g``,
    ``d_p`` [m], ``M``, ``Mc`` [N m], ``crane_speed`` [rad/s] (``w (f + speed error)``), ``time`` [s]
    and the termination flags. One env's are numpy scalars (``np.float64``, ``np.bool_``: values
    with a ``dtype``, as torchrl's info reader needs), ``N`` envs' arrays."""
    num, flag = xp.number, xp.flag
    return {
        "d_g": num(y[O_ZG] * OFFSET_TOL),
        "d_p": num(y[O_ZP] * OFFSET_TOL),
        "M": num(y[O_M] * m_max),
        "Mc": num(y[O_MC] * m_max),
        "crane_speed": num((y[O_SPEED] + final_speed) * w),
        "time": num(t),
        "sway_limit": flag(sway),
        "non_finite": flag(non_finite),
    }


__all__ = [
    "GAP_KEYS",
    "INFO_KEYS",
    "INFO_ROWS",
    "SEGMENT_GAP_KEYS",
    "band_rows",
    "gap_info",
    "gap_rows",
    "step_info",
    "sway_exceeded",
    "tripped",
]
