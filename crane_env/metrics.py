"""The yardsticks of every task (spec §4, §8): the project's one definition.

Used by the environment's episode info, by ``evaluate.py``, by training and by the tests. The
shared yardsticks (:data:`COMMON_UNITS`) are computed alike for every task; what a task changes is
its usable band (its final speed and the positions that must stay within 5 cm, spec §4 for the
start-up, §8 for the stop and the move) and the figures it reports besides (``t95`` for the
start-up, the stopping angle, the peak speed): :meth:`crane_env.tasks.base.Task.band` and
:meth:`~crane_env.tasks.base.Task.report`.
All functions take time series with time on axis 0 (any batch axes may follow) and
return floats for a single rollout or arrays over the batch axes. A yardstick that is
undefined (``t95`` never reached, ``time_to_usable`` not reached) is NaN in arrays and in a
step's ``info`` (:func:`to_info`), and ``None`` in :func:`yardsticks`' JSON-ready dict.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

#: Tolerances of the usable band (spec §4).
SPEED_TOL = 0.02  # |beta' - omega*| <= 2 % of omega*
OFFSET_TOL = 0.05  # |d_g|, |d_p| <= 5 cm
T95_FRACTION = 0.95
#: Length of the tail over which residual sway is measured and the band must hold [s].
TAIL = 10.0
#: Default evaluation horizon [s].
HORIZON = 40.0

#: The yardsticks every task shares, in reporting order, with units.
COMMON_UNITS: dict[str, str] = {
    "time_to_usable": "s",
    "residual_d_g": "m",
    "residual_d_p": "m",
    "residual_nu1": "rad",
    "residual_nu": "rad",
    "peak_elastic_torque": "N m",
    "dynamic_factor": "-",
    "peak_drive_torque": "N m",
    "rms_drive_torque": "N m",
    "energy": "J",
    "torque_rate_integral": "N m",
}
#: The start-up's yardsticks in reporting order, with units (spec §4: ``t95`` first).
METRIC_UNITS: dict[str, str] = {"t95": "s", **COMMON_UNITS}


def metric_units(task=None) -> dict[str, str]:
    """The yardsticks of ``task`` (a :class:`~crane_env.tasks.base.Task`; the start-up by default),
    in reporting order, with units."""
    if task is None:
        return METRIC_UNITS
    extra = dict(task.report_units)
    return {**extra, **COMMON_UNITS} if task.report_first else {**COMMON_UNITS, **extra}


def beats(values: dict[str, float | None], reference: dict[str, float | None], task=None) -> dict[str, bool]:
    """Per yardstick (:func:`metric_units`) both dicts hold: is ``values`` better than ``reference``? Lower
    is better for every one.

    With a ``task``, its reported-only figures are left out (spec §4: ``t95``; §8: the stop's
    energy and stopping angle, :attr:`~crane_env.tasks.base.Task.reported_only`).

    A yardstick ``values`` leaves undefined (``None``: never reached) is not beaten; one the
    reference never reaches (the direct start's ``time_to_usable``) is beaten by any value.
    """
    out = {}
    skip = () if task is None else task.reported_only
    names = metric_units(task)  # (not the optimality gap beside them: limit_s, ratio)
    for key in [k for k in values if k in reference and k in names and k not in skip]:
        v, r = values.get(key), reference.get(key)
        out[key] = v is not None and (r is None or v < r)
    return out


def _first_time(t: np.ndarray, cond: np.ndarray) -> np.ndarray:
    """First ``t`` where ``cond`` holds along axis 0, NaN where it never does."""
    idx = np.argmax(cond, axis=0)
    return np.where(cond.any(axis=0), t[idx], np.nan)


def t95(t: np.ndarray, beta_d: np.ndarray, omega_star: float) -> np.ndarray:
    """First time ``beta' >= 0.95 omega*`` [s] (spec §4)."""
    return _first_time(t, beta_d >= T95_FRACTION * omega_star)


def usable(beta_d: np.ndarray, d_g: np.ndarray, d_p: np.ndarray, omega_star: float) -> np.ndarray:
    """The start-up's usable band (spec §4): speed within 2 % of ``omega*``, both offsets within 5 cm."""
    return in_band(beta_d - omega_star, [d_g, d_p], omega_star)


def in_band(speed_error: np.ndarray, positions, w: float) -> np.ndarray:
    """Boolean series: inside a usable band, ``|speed_error| <= 2 % w`` and every position within 5 cm
    (spec §4, §8; each task says which speed error and which positions: its ``band``)."""
    ok = np.abs(speed_error) <= SPEED_TOL * w
    for d in positions:
        ok = ok & (np.abs(d) <= OFFSET_TOL)
    return ok


def time_to_usable(t: np.ndarray, beta_d, d_g, d_p, omega_star: float, tail: float = TAIL) -> np.ndarray:
    """Earliest time after which the start-up stays usable to the end of the rollout [s] (spec §4).

    NaN (not reached) when the band holds for less than the last ``tail`` seconds.
    """
    return usable_from(t, usable(beta_d, d_g, d_p, omega_star), tail)


def usable_from(t: np.ndarray, ok: np.ndarray, tail: float = TAIL) -> np.ndarray:
    """Earliest time after which ``ok`` holds to the end of the rollout [s] (``time_to_usable`` of
    a band series); NaN when it holds for less than the last ``tail`` seconds."""
    # index of the first sample of the final all-true run: 1 + last False index
    rev_bad = (~ok)[::-1]
    last_bad = ok.shape[0] - 1 - np.argmax(rev_bad, axis=0)
    start = np.where(rev_bad.any(axis=0), last_bad + 1, 0)
    reached = start < ok.shape[0]
    t_start = t[np.minimum(start, ok.shape[0] - 1)]
    return np.where(reached & (t_start <= t[-1] - tail + 1e-9), t_start, np.nan)


def tail_mask(t: np.ndarray, tail: float = TAIL) -> np.ndarray:
    """Samples in the last ``tail`` seconds of the rollout."""
    return t >= t[-1] - tail - 1e-9


def _trapezoid(y: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.trapezoid(y, t, axis=0)


def compute(
    t: np.ndarray, *, beta_d: np.ndarray, omega_star: float, tail: float = TAIL, **channels: Any
) -> dict[str, np.ndarray]:
    """Every spec §4 yardstick of one start-up (or a batch), as arrays (NaN = undefined): ``t95``, then
    :func:`shared`'s with the start-up's band; ``channels``: :func:`shared`'s keyword arguments."""
    ok = usable(beta_d, channels["d_g"], channels["d_p"], omega_star)
    return {"t95": t95(t, beta_d, omega_star), **shared(t, ok, tail=tail, **channels)}


def shared(
    t: np.ndarray,
    ok: np.ndarray,
    *,
    d_g: np.ndarray,
    d_p: np.ndarray,
    nu1: np.ndarray,
    nu: np.ndarray,
    Mc: np.ndarray,
    M: np.ndarray,
    alpha_d: np.ndarray,
    M0: float,
    tail: float = TAIL,
) -> dict[str, np.ndarray]:
    """The yardsticks every task shares (:data:`COMMON_UNITS`), ``ok`` the task's usable band series.

    ``torque_rate_integral`` ``∫|M'| dt`` is the total variation of the sampled ``M``:
    exact for the torque-controlled drive sampled at any command boundaries (its ``M``
    is monotone between them), and converging for dense sampling otherwise.
    """
    t = np.asarray(t, dtype=np.float64)
    tm = tail_mask(t, tail)
    absMc = np.abs(Mc)
    return {
        "time_to_usable": usable_from(t, ok, tail),
        "residual_d_g": np.abs(d_g[tm]).max(axis=0),
        "residual_d_p": np.abs(d_p[tm]).max(axis=0),
        "residual_nu1": np.abs(nu1[tm]).max(axis=0),
        "residual_nu": np.abs(nu[tm]).max(axis=0),
        "peak_elastic_torque": absMc.max(axis=0),
        "dynamic_factor": absMc.max(axis=0) / M0 if M0 > 0 else np.full(absMc.shape[1:], np.nan),
        "peak_drive_torque": np.abs(M).max(axis=0),
        "rms_drive_torque": np.sqrt(_trapezoid(M**2, t) / (t[-1] - t[0])),
        "energy": _trapezoid(np.maximum(M * alpha_d, 0.0), t),
        "torque_rate_integral": np.abs(np.diff(M, axis=0)).sum(axis=0),
    }


def scores(values: Iterable[float | None], name: str = "values") -> np.ndarray:
    """``values`` as a float64 array, ``None`` as ``inf``; ``ValueError`` for NaN, ``-inf`` or no value."""
    x = np.array([math.inf if v is None else float(v) for v in values], dtype=np.float64)
    if x.size == 0:
        raise ValueError(f"{name}: no value")
    if np.isnan(x).any() or np.isneginf(x).any():
        raise ValueError(f"{name}: NaN or -inf among the values (an undefined score is None or inf)")
    return x


def percentile(values: Iterable[float | None], q: float) -> float:
    """The ``q``-th percentile (0-100) of ``values`` by numpy's default linear interpolation,
    with ``inf`` (or ``None``) larger than any number: ``inf`` as soon as an infinite sample
    has a weight in the interpolation (where ``numpy.percentile`` may give NaN)."""
    if not 0.0 <= q <= 100.0:
        raise ValueError(f"q must be in [0, 100], got {q!r}")
    x = np.sort(scores(values))
    h = (x.size - 1) * q / 100.0
    lo = math.floor(h)
    frac = h - lo
    if frac == 0.0 or lo + 1 >= x.size:
        return float(x[lo])
    a, b = x[lo], x[lo + 1]
    return math.inf if math.isinf(b) else float(a + (b - a) * frac)


def to_json(values: dict[str, Any]) -> dict[str, float | None]:
    """Scalar yardsticks as JSON-ready floats, NaN as ``None``."""
    out: dict[str, float | None] = {}
    for k, v in values.items():
        v = float(v)
        out[k] = v if math.isfinite(v) else None
    return out


def to_info(values: dict[str, Any]) -> dict[str, float]:
    """Scalar yardsticks as floats for an env's ``info``, one the episode did not reach (``None`` or NaN:
    ``t95``, ``time_to_usable``) as ``inf`` (never).

    Numeric and NaN-free, so RL libraries that stack infos into arrays (tianshou's buffer, whose NaN
    guard refuses NaN, torchrl's batched envs) can store them; reports use :func:`to_json` (``None``,
    JSON ``null``).
    """
    return {k: math.inf if v is None or v != v else float(v) for k, v in values.items()}


def yardsticks(
    rollout, params, omega_star: float | None = None, tail: float = TAIL, task=None, theta: float = 0.0
) -> dict[str, float | None]:
    """The yardsticks of a single :class:`~crane_env.simulate.Rollout`, as a JSON-ready dict."""
    return to_json(rollout_metrics(rollout, params, omega_star, tail, task, theta))


def rollout_metrics(
    rollout, params, omega_star: float | None = None, tail: float = TAIL, task=None, theta: float = 0.0
) -> dict[str, np.ndarray]:
    """The yardsticks of a (possibly batched) absolute rollout of ``task`` (the start-up by default),
    as arrays in :func:`metric_units` order.

    ``omega_star``: the task's reference speed ``w`` (``params.omega_star`` by default); ``theta``:
    the episode's target angle [rad] (the move's).
    """
    r = rollout
    w = params.omega_star if omega_star is None else omega_star
    series = dict(
        d_g=r.d_g, d_p=r.d_p, nu1=r.nu1, nu=r.nu, Mc=r.Mc, M=r.M, alpha_d=r.alpha_d, M0=params.M0, tail=tail
    )
    if task is None:
        return compute(r.t, beta_d=r.beta_d, omega_star=w, **series)
    if task.tail is not None:
        series["tail"] = task.tail
    speed_error, positions = task.band(r, params, w, theta)
    common = shared(r.t, in_band(speed_error, positions, w), **series)  # (tail: the task's)
    extra = task.report(r, params, w, theta)
    return {**extra, **common} if task.report_first else {**common, **extra}
