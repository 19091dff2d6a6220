"""Summaries of scores where some are infinite, and the reporting over training seeds (spec §9).

A per-plant ratio ``time_to_usable / LP limit`` is ``inf`` on a plant where the controller never
becomes usable (spec §9: "counts as infinitely slow"), so every statistic here takes ``inf``
as larger than any number and never turns it into NaN:

* :func:`percentile` -- numpy's default (``"linear"``) percentile, ``inf`` wherever the
  interpolation gives any weight to an infinite sample;
* :func:`iqm` -- the interquartile mean (the mean of the middle 50 %, ``scipy.stats.trim_mean``
  with 25 % cut at each end, as rliable computes it);
* :func:`ratio_summary` -- per controller: ``ratio_median``, ``ratio_p90``, ``ratio_iqm`` and
  ``usable_fraction`` of its per-plant ratios;
* :func:`bootstrap_ci` -- a statistic (the IQM by default) over per-seed scores with its
  percentile-bootstrap 95 % confidence interval (``scipy.stats.bootstrap``; the rliable protocol
  for few runs without the rliable package and its dependencies);
* :func:`episode_ratio` -- one episode's ratio ``time_to_usable / limit`` (the env's own ``ratio``
  when its last step's ``info`` gave one);
* :func:`stratified_bootstrap_ci` -- the IQM of the runs of several tasks with its stratified
  bootstrap interval (rliable's aggregate: each task's runs resampled on their own);
* :func:`json_value`, :func:`json_row` -- numbers for a JSON report: ``None`` (``null``) for ``inf``
  or NaN, the infinite ones listed.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import numpy as np

from crane_env.metrics import percentile  # (the one definition: the env's segment ratios use it)
from crane_env.metrics import scores as _scores

#: The confidence level of :func:`bootstrap_ci`.
CONFIDENCE = 0.95
#: Bootstrap resamples of :func:`bootstrap_ci`.
N_RESAMPLES = 10_000
#: The keys of :func:`ratio_summary`, in reporting order.
RATIO_KEYS = ("ratio_median", "ratio_p90", "ratio_iqm", "usable_fraction")


def iqm(values: Iterable[float | None], axis: int | None = None) -> float | np.ndarray:
    """The interquartile mean: the mean of the middle 50 % (``scipy.stats.trim_mean``, 25 % cut
    at each end); ``inf`` when an infinite sample is in the middle half.

    With ``axis`` (an array of resamples, as ``scipy.stats.bootstrap`` passes them), the IQM along
    that axis, unchecked.
    """
    from scipy.stats import trim_mean

    if axis is not None:
        return trim_mean(np.asarray(values, dtype=np.float64), 0.25, axis=axis)
    return float(trim_mean(_scores(values), 0.25))


def ratio_summary(ratios: Iterable[float | None]) -> dict[str, float]:
    """The per-plant yardstick's summary (spec §9) of one controller's ratios
    ``time_to_usable / limit`` (``inf`` or ``None``: never usable on that plant).

    Returns:
        ``ratio_median``, ``ratio_p90`` (:func:`percentile` 50, 90), ``ratio_iqm`` (:func:`iqm`),
        ``usable_fraction`` (the fraction of finite ratios), ``n_plants``; the ratios may be ``inf``.
    """
    x = _scores(ratios, "ratios")
    if (x < 0).any():
        raise ValueError("ratios must be >= 0")
    return {
        "ratio_median": percentile(x, 50.0),
        "ratio_p90": percentile(x, 90.0),
        "ratio_iqm": iqm(x),
        "usable_fraction": float(np.isfinite(x).mean()),
        "n_plants": int(x.size),
    }


def bootstrap_ci(
    scores: Sequence[float | None],
    statistic: Callable[..., Any] = iqm,
    confidence: float = CONFIDENCE,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
) -> dict[str, float]:
    """``statistic`` of per-seed ``scores`` and its percentile-bootstrap confidence interval.

    ``statistic(x, axis=...)`` reduces along ``axis`` (as :func:`iqm`, ``numpy.median``, ``numpy.mean``).

    The resampling is ``scipy.stats.bootstrap`` (``method="percentile"``, which stays defined
    for the handful of training seeds where BCa does not). ``inf`` scores (a seed never usable
    on enough plants) are allowed: the interval's ends are then :func:`percentile` of the
    bootstrap distribution, ``inf`` where it is. One score gives the interval ``[score, score]``.

    Returns:
        ``{"value", "ci_low", "ci_high", "n"}`` (floats; ``inf`` possible, never NaN).
    """
    from scipy.stats import bootstrap

    x = _scores(scores, "scores")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    value = float(statistic(x, axis=0))
    if x.size == 1 or np.all(x == x[0]):
        return {"value": value, "ci_low": value, "ci_high": value, "n": int(x.size)}
    with np.errstate(invalid="ignore"), warnings.catch_warnings():
        # inf - inf in scipy's standard error of infinite resamples
        warnings.simplefilter("ignore", RuntimeWarning)
        res = bootstrap(
            (x,),
            statistic,
            confidence_level=confidence,
            n_resamples=n_resamples,
            method="percentile",
            vectorized=True,
            rng=np.random.default_rng(seed),
        )
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    if not (math.isfinite(lo) and math.isfinite(hi)):  # infinite resamples: the percentiles taken inf-aware
        dist = res.bootstrap_distribution
        tail = 100.0 * (1.0 - confidence) / 2.0
        lo, hi = percentile(dist, tail), percentile(dist, 100.0 - tail)
    return {"value": value, "ci_low": lo, "ci_high": hi, "n": int(x.size)}


def episode_ratio(yardsticks: Mapping[str, Any], limit: float) -> float:
    """One episode's ratio ``time_to_usable / limit`` (``inf`` when never usable).

    An env that states its own (the ``-v1`` ids' last ``info``: ``ratio``, kept in the yardsticks by
    :func:`agents.evaluation.evaluate_controller`, ``None`` if never usable) is taken as it is; else it
    is computed from the yardsticks' ``time_to_usable`` and ``limit``, the episode's LP limit [s]
    (:func:`agents.baselines.lp_limit`).
    """
    if "ratio" in yardsticks:  # (None: never usable; manual mode's ratio is its segments', spec §10)
        own = yardsticks["ratio"]
        return math.inf if own is None else float(own)
    t = yardsticks.get("time_to_usable")
    return math.inf if t is None else float(t) / float(limit)


def stratified_bootstrap_ci(
    groups: Sequence[Sequence[float | None]],
    confidence: float = CONFIDENCE,
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
) -> dict[str, float]:
    """The IQM of the pooled scores of several tasks (``groups``: each task's per-seed scores) and its
    stratified percentile-bootstrap confidence interval: each resample draws every task's runs with
    replacement from that task's own, so each task keeps its number of runs (rliable's protocol for
    an aggregate over tasks). One group is the plain bootstrap of :func:`bootstrap_ci`. ``inf``
    scores are allowed; the interval's ends are :func:`percentile` of the bootstrap distribution.

    Returns:
        ``{"value", "ci_low", "ci_high", "n"}`` (floats; ``inf`` possible, never NaN).
    """
    xs = [_scores(g, "scores") for g in groups]
    if not xs:
        raise ValueError("groups: no group")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    pooled = np.concatenate(xs)
    value = iqm(pooled)
    rng = np.random.default_rng(seed)
    draws = [x[rng.integers(0, x.size, size=(n_resamples, x.size))] for x in xs]
    with np.errstate(invalid="ignore"):
        dist = iqm(np.concatenate(draws, axis=1), axis=1)
    tail = 100.0 * (1.0 - confidence) / 2.0
    return {
        "value": value,
        "ci_low": percentile(dist, tail),
        "ci_high": percentile(dist, 100.0 - tail),
        "n": int(pooled.size),
    }


def json_value(v: Any) -> Any:
    """A JSON-ready number: ``None`` for ``inf`` / NaN (JSON has neither), ints and other values as given."""
    if isinstance(v, (float, np.floating)):
        v = float(v)
        return v if math.isfinite(v) else None
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    return v


def json_row(row: Any) -> Any:
    """Numbers for JSON, through nested dicts and lists: ``inf`` and NaN ``null``, and each dict
    with infinite entries lists them under ``"infinite"`` (so a reader tells "infinitely slow"
    from "not measured")."""
    if isinstance(row, Mapping):
        out = {k: json_row(v) for k, v in row.items()}
        inf = [k for k, v in row.items() if isinstance(v, (float, np.floating)) and math.isinf(v)]
        if inf:
            out["infinite"] = inf
        return out
    if isinstance(row, (list, tuple)):
        return [json_row(v) for v in row]
    return json_value(row)
