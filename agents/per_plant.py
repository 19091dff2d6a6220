"""Per-plant evaluation (spec §9): every controller on held-out plants, each judged against its own plant's LP
limit.

A random env (``SlewCraneRandom-v0``, the stop's and the move's) draws its plant at each reset;
an informed one (``SlewCraneInformed-v0``, ...) also draws what the crane measures of it
(``env.unwrapped.measured_params``). Here:

* :func:`draw_plants` -- ``n`` plants exactly as the env draws them: the env reset with seeds
  ``seed, seed+1, ...`` (its params, target speed, the move's target angle, the measured
  params), each with its evaluation horizon and its own LP limit (:func:`plant_limit`: spec §4 / §8
  on the true plant, cached);
* :func:`evaluate_plants` -- every controller on every plant through the same env with the same
  reset seed, so each sees the same plant *and* the same sensor noise on plant ``i``. The
  classical baselines are designed per plant (:func:`design_params`): from the nominal params for
  a blind env, from the measured ones for an informed env (the ``optimal`` baseline of a blind
  env is so the nominal LP plan, run open loop on the plant); policies are run as they are;
* :func:`summarise` -- per controller the ratios ``time_to_usable / limit`` (``inf`` where it
  never becomes usable) summarised by :func:`agents.reporting.ratio_summary`: ``ratio_median``,
  ``ratio_p90``, ``ratio_iqm``, ``usable_fraction``;
* :func:`write_report` -- ``metrics.json``, ``metrics.md``, ``plants.csv`` and ``ratios.png``
  (the ratios' ECDF per controller) in a folder: what ``evaluate.py --env SlewCraneRandom-v0
  --episodes N`` writes.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crane_env import DEFAULT_PARAMS, CraneParams
from crane_env.limit import episode_limit
from crane_env.tasks import make_task

from .baselines import ALL_BASELINES, PER_PLANT_BASELINES, design_kwargs, make_baseline, supports
from .reporting import RATIO_KEYS, json_row, ratio_summary

#: The plant parameters the random envs draw (spec §9), written to ``plants.csv``.
PLANT_FIELDS = ("m", "m1", "l", "l1", "rho", "c")
#: The sensor settings of the command line.
SENSORS = ("ideal", "realistic")
SEED_MAX = 2**32 - 1
#: The ratio axis' ticks of :func:`plot_ratios` (those within the data's range).
PLOT_TICKS = (0.8, 0.9, 1.0, 1.1, 1.2, 1.5, 2.0, 3.0, 4.0, 5.0, 7.0, 10.0, 15.0, 20.0, 30.0, 50.0, 100.0)


# --------------------------------------------------------------------------- env ids
def per_plant_env_ids() -> list[str]:
    """The env ids that draw their plant per episode: each task's random and informed env."""
    from crane_env.tasks import TASKS

    return [i for t in TASKS.values() for i, kw in t.env_variants().items() if kw.get("randomize")]


def is_per_plant(env_id: str) -> bool:
    """Whether ``env_id`` draws its plant at each reset (a per-plant report's env)."""
    return env_id in per_plant_env_ids()


def sensor_kwargs(sensors: str | Mapping[str, float] | None) -> dict[str, Any]:
    """The env's keyword arguments for ``sensors`` (none for ideal sensors, the default of every env)."""
    if sensors is None or (isinstance(sensors, str) and sensors == "ideal"):
        return {}
    if isinstance(sensors, str) and sensors not in SENSORS:
        raise ValueError(
            f"sensors must be one of {', '.join(SENSORS)} or a mapping of noise figures, got {sensors!r}"
        )
    return {"sensors": sensors}


def sensors_label(sensors: str | Mapping[str, float] | None) -> str | dict:
    """``sensors`` as reported: ``"ideal"``, ``"realistic"`` or the mapping of noise figures."""
    return "ideal" if sensors is None else sensors if isinstance(sensors, str) else dict(sensors)


# --------------------------------------------------------------------------- plants
@dataclass(frozen=True)
class Plant:
    """One held-out plant as the env draws it at ``reset(seed=seed)``.

    Attributes:
        index: its place in the draw (0, 1, ...).
        seed: the reset seed (also that of the sensor noise).
        params: the true plant.
        target_speed: the episode's reference speed [rad/s].
        target_angle: the move's target [rad] (0 for the start-up and the stop).
        measured: what an informed env measures of it (``None``: a blind env).
        horizon: the evaluation horizon [s].
        limit: its LP limit [s] (spec §4 / §8 on ``params``).
    """

    index: int
    seed: int
    params: CraneParams
    target_speed: float
    target_angle: float
    measured: CraneParams | None
    horizon: float
    limit: float


def plant_limit(p: CraneParams, target_speed: float | None = None, task=None, theta: float = 0.0) -> float:
    """The LP limit of ``task`` on the plant ``p`` [s] (spec §4, §8: the length of the shortest
    zero-residual plan, :func:`crane_env.limit.episode_limit`, cached; ``theta`` the move's
    target angle [rad]); NaN for a task whose episode is a run of segments (manual mode: each
    segment has its own, :func:`crane_env.limit.segment_limit`)."""
    if make_task(task).segmented:
        return math.nan
    return episode_limit(p, task, target_speed, theta)


def draw_plants(
    env_id: str,
    n: int,
    seed: int,
    *,
    options: Mapping[str, Any] | None = None,
    horizon: float | None = None,
    sensors: str | Mapping[str, float] | None = None,
    progress: Callable[[str], None] | None = None,
) -> list[Plant]:
    """The ``n`` plants of ``env_id`` at reset seeds ``seed .. seed+n-1`` (``options``: every reset's,
    e.g. the move's ``{"target_angle": 90}``, or CraneParams fields that pin the plant), with their
    horizons (``horizon``, else the task's for that plant) and LP limits.

    Raises:
        ValueError: for an env that does not draw its plant, a bad ``n`` or ``seed``.
    """
    import gymnasium as gym

    from agents.evaluation import env_task

    task = env_task(env_id)
    if not is_per_plant(env_id):
        raise ValueError(
            f"{env_id} does not draw its plant per episode; choose from {', '.join(per_plant_env_ids())}"
        )
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n (plants) must be an integer >= 1, got {n!r}")
    if (
        isinstance(seed, bool)
        or not isinstance(seed, (int, np.integer))
        or not 0 <= seed <= SEED_MAX - (n - 1)
    ):
        raise ValueError(f"seed must be an integer in [0, {SEED_MAX - (n - 1)}] for {n} plants, got {seed!r}")
    env = gym.make(env_id, **sensor_kwargs(sensors))
    plants = []
    try:
        for i in range(n):
            env.reset(seed=int(seed) + i, options=None if options is None else dict(options))
            base = env.unwrapped
            p, w, theta = base.params, float(base.target_speed), float(base.target_angle)
            h = task.horizon(p, w, theta) if horizon is None else float(horizon)
            if progress is not None and i % 10 == 0:
                progress(f"plants: LP limit of plant {i + 1}/{n}")
            plants.append(
                Plant(
                    i,
                    int(seed) + i,
                    p,
                    w,
                    theta,
                    getattr(base, "measured_params", None),
                    h,
                    plant_limit(p, w, task, theta),
                )
            )
    finally:
        env.close()
    return plants


def design_params(plant: Plant, nominal: CraneParams = DEFAULT_PARAMS) -> CraneParams:
    """The parameters a baseline is designed from on ``plant``: what an informed env measures,
    else (blind) the nominal ones."""
    return nominal if plant.measured is None else plant.measured


# --------------------------------------------------------------------------- evaluation
@dataclass
class PerPlantResult:
    """What :func:`evaluate_plants` measured.

    Attributes:
        env_id, seed, sensors: the env, the first reset seed, the sensors.
        plants: the plants (:func:`draw_plants`).
        time_to_usable: per controller, per plant, [s] (``None``: never usable).
        design_failures: per controller, the plant indices where its design failed (counted as
            never usable there), with the reason of the first.
        seconds: wall time per stage: ``plants`` (draws and LP limits) and per controller.
        options: the resets' options.
    """

    env_id: str
    seed: int
    sensors: str | dict
    plants: list[Plant]
    time_to_usable: dict[str, list[float | None]] = field(default_factory=dict)
    design_failures: dict[str, list[int]] = field(default_factory=dict)
    failure_reasons: dict[str, str] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    options: dict[str, Any] | None = None

    @property
    def limits(self) -> np.ndarray:
        """The plants' LP limits [s]."""
        return np.array([p.limit for p in self.plants])

    def ratios(self, name: str) -> np.ndarray:
        """``time_to_usable / limit`` per plant of controller ``name`` (``inf``: never usable)."""
        ttu = np.array([math.inf if t is None else t for t in self.time_to_usable[name]])
        return ttu / self.limits

    @property
    def informed(self) -> bool:
        """Whether the baselines were designed from measured parameters."""
        return any(p.measured is not None for p in self.plants)


def check_policy(policy: Any, env_id: str, name: str = "policy") -> None:
    """Refuse a policy whose observation does not have the env's shape (``ValueError`` naming ``name``;
    a policy with a frame stack of ``k`` observes ``k`` of the env's observations)."""
    import gymnasium as gym

    space = getattr(getattr(policy, "model", None), "observation_space", None)
    if space is None:
        return
    env = gym.make(env_id)
    have = env.observation_space.shape
    env.close()
    k, extra = int(getattr(policy, "n_stack", 1)), int(getattr(policy, "obs_extra", 0))
    if tuple(space.shape) != (k * (have[0] + extra), *have[1:]):
        raise ValueError(f"{name}: the policy observes {tuple(space.shape)}, {env_id} gives {tuple(have)}")


def evaluate_plants(
    env_id: str,
    plants: Sequence[Plant],
    baselines: Sequence[str] | None = None,
    policies: Mapping[str, Any] | None = None,
    *,
    sensors: str | Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
    nominal: CraneParams = DEFAULT_PARAMS,
    progress: Callable[[str], None] | None = None,
) -> PerPlantResult:
    """Every controller on every plant of ``plants`` (drawn from ``env_id`` with the same ``options``).

    Args:
        baselines: baseline names (default: those of :data:`PER_PLANT_BASELINES` the task
            supports), each designed per plant from :func:`design_params` (a design that fails on a plant
            counts as never usable there, see :attr:`PerPlantResult.design_failures`).
        policies: ``{row name: controller}`` run as they are (e.g. ``{"policy": load_policy(...)}``).
        sensors: the env's sensors (ideal by default), the same for every controller; the
            baselines are designed for them (the full-state ones with a Kalman observer when not ideal).
    """
    from agents.evaluation import env_task, evaluate_controller

    task = env_task(env_id)
    names = [n for n in PER_PLANT_BASELINES if supports(n, task)] if baselines is None else list(baselines)
    unknown = [n for n in names if n not in ALL_BASELINES]
    if unknown:
        raise ValueError(f"baselines: unknown {', '.join(unknown)}; choose from {', '.join(ALL_BASELINES)}")
    unsupported = [n for n in names if not supports(n, task)]
    if unsupported:
        raise ValueError(f"baselines: {', '.join(unsupported)} have no design for the {task.name} task")
    policies = dict(policies or {})
    clash = sorted(set(policies) & set(names))
    if clash:
        raise ValueError(f"policies: the row names {', '.join(clash)} are baselines' names")
    if not plants:
        raise ValueError("plants: no plant")
    env_kwargs = sensor_kwargs(sensors)
    opts = None if options is None else dict(options)
    result = PerPlantResult(env_id, plants[0].seed, sensors_label(sensors), list(plants), options=opts)
    rows = names + list(policies)
    result.time_to_usable = {n: [] for n in rows}
    result.seconds = {n: 0.0 for n in rows}
    # (name, design params, w, theta) -> controller or its ValueError (blind designs are shared)
    designs: dict[tuple, Any] = {}
    # plant by plant: its designs share their caches (the move's ramp and lqr, an LP plan)
    for k, plant in enumerate(plants):
        for name in rows:
            t0 = time.perf_counter()
            ctrl = (
                policies[name]
                if name in policies
                else design_baseline(name, plant, task, nominal, designs, sensors)
            )
            if isinstance(ctrl, ValueError):  # no design for this plant: never usable on it
                result.design_failures.setdefault(name, []).append(plant.index)
                result.failure_reasons.setdefault(name, " ".join(str(ctrl).split()))
                ttu = None
            else:
                _, m = evaluate_controller(
                    ctrl, None, plant.horizon, env_id=env_id, seed=plant.seed, options=opts, **env_kwargs
                )
                ttu = m["time_to_usable"]
            result.time_to_usable[name].append(ttu)
            result.seconds[name] += time.perf_counter() - t0
        if progress is not None and ((k + 1) % 10 == 0 or k + 1 == len(plants)):
            progress(f"evaluated {k + 1}/{len(plants)} plants ({sum(result.seconds.values()):.0f} s)")
    return result


def design_baseline(name: str, plant: Plant, task, nominal: CraneParams, designs: dict, sensors=None):
    """Baseline ``name`` designed for ``plant`` (:func:`design_params`) and the ``sensors`` it will see
    (one per design, kept in ``designs``), or the ``ValueError`` of a design that fails."""
    key = (name, design_params(plant, nominal), plant.target_speed, plant.target_angle)
    if key not in designs:
        try:
            designs[key] = make_baseline(
                name,
                key[1],
                target_speed=plant.target_speed,
                task=task,
                theta=plant.target_angle,
                sensors=sensors,
                **design_kwargs(name, plant.measured is not None),
            )
        except ValueError as exc:
            designs[key] = exc
    return designs[key]


def per_plant_report(
    env_id: str,
    n: int,
    seed: int,
    baselines: Sequence[str] | None = None,
    policies: Mapping[str, Any] | None = None,
    *,
    sensors: str | Mapping[str, float] | None = None,
    options: Mapping[str, Any] | None = None,
    horizon: float | None = None,
    out_dir: str | Path | None = None,
    plots: bool = True,
    progress: Callable[[str], None] | None = None,
) -> tuple[PerPlantResult, dict[str, dict[str, Any]]]:
    """:func:`draw_plants`, :func:`evaluate_plants`, :func:`summarise` and (with ``out_dir``)
    :func:`write_report`: the per-plant report of ``env_id`` on ``n`` plants from ``seed``.

    Returns:
        the measurements and the summary as written to ``metrics.json``.
    """
    for name, policy in (policies or {}).items():
        check_policy(policy, env_id, name)
    t0 = time.perf_counter()
    plants = draw_plants(
        env_id, n, seed, options=options, horizon=horizon, sensors=sensors, progress=progress
    )
    t_plants = time.perf_counter() - t0
    result = evaluate_plants(
        env_id, plants, baselines, policies, sensors=sensors, options=options, progress=progress
    )
    result.seconds = {"plants": t_plants, **result.seconds}
    summary = summarise(result)
    if out_dir is not None:
        write_report(result, out_dir, plots=plots)
    return result, summary


# --------------------------------------------------------------------------- summary and files
def summarise(result: PerPlantResult) -> dict[str, dict[str, Any]]:
    """Per controller: :func:`~agents.reporting.ratio_summary` of its ratios, ``n_usable``,
    ``design_failures`` and the run's ``env_id``, ``seed``, ``sensors`` (ratios may be ``inf``)."""
    out = {}
    for name in result.time_to_usable:
        r = result.ratios(name)
        out[name] = {
            **ratio_summary(r),
            "n_usable": int(np.isfinite(r).sum()),
            "design_failures": len(result.design_failures.get(name, [])),
            "env_id": result.env_id,
            "seed": result.seed,
            "sensors": result.sensors,
        }
    return out


def _describe(result: PerPlantResult) -> str:
    seeds = f"{result.seed}..{result.seed + len(result.plants) - 1}"
    design = "the measured parameters of each plant" if result.informed else "the nominal parameters"
    lims = result.limits
    return (
        f"{len(result.plants)} plants of {result.env_id} (reset seeds {seeds}), sensors: {result.sensors}; "
        f"baselines designed from {design}. Each controller judged by time_to_usable / its plant's own "
        f"LP limit (LP limits {lims.min():.2f}-{lims.max():.2f} s, median {np.median(lims):.2f} s); "
        "a plant where it never becomes usable counts as infinitely slow (∞ here, null in metrics.json "
        'and listed under its "infinite" key).'
    )


def _fmt_ratio(v: float) -> str:
    from agents.evaluation import _fmt

    return "∞" if math.isinf(v) else _fmt(v)


def format_ratio_table(summary: Mapping[str, Mapping[str, Any]]) -> str:
    """The markdown table of :func:`summarise`: one row per controller."""
    lines = [
        "| controller | ratio median | ratio p90 | ratio IQM | usable fraction | usable plants |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for name, row in summary.items():
        fails = f" ({row['design_failures']} without a design)" if row.get("design_failures") else ""
        lines.append(
            f"| {name} | {_fmt_ratio(row['ratio_median'])} | {_fmt_ratio(row['ratio_p90'])} "
            f"| {_fmt_ratio(row['ratio_iqm'])} | {row['usable_fraction']:.3f} "
            f"| {row['n_usable']}/{row['n_plants']}{fails} |"
        )
    return "\n".join(lines)


def write_report(
    result: PerPlantResult, out_dir: str | Path, plots: bool = True
) -> dict[str, dict[str, Any]]:
    """``metrics.json`` (``{controller: summary}``, ``inf`` as ``null``), ``metrics.md``, ``plants.csv``
    and (``plots``) ``ratios.png`` in ``out_dir``; returns the summary."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = summarise(result)
    (out / "metrics.json").write_text(
        json.dumps({k: json_row(v) for k, v in summary.items()}, indent=2) + "\n"
    )
    notes = [_describe(result)]
    for name, idx in result.design_failures.items():
        notes.append(
            f"{name}: no design on {len(idx)} plant(s) (counted as never usable): "
            f"{result.failure_reasons[name]}"
        )
    timing = ", ".join(f"{k} {v:.1f} s" for k, v in result.seconds.items())
    if timing:
        notes.append(f"Wall time: {timing}.")
    (out / "metrics.md").write_text(
        "# Per-plant yardstick (spec §9)\n\n"
        + "\n\n".join(notes)
        + "\n\n"
        + format_ratio_table(summary)
        + "\n"
    )
    write_plants_csv(result, out / "plants.csv")
    if plots:
        plot_ratios(result, out / "ratios.png")
    return summary


def write_plants_csv(result: PerPlantResult, path: Path) -> None:
    """One row per plant: its seed, params, target angle, measured params (informed), horizon, LP
    limit, then each controller's ``time_to_usable`` (empty: never usable) and ratio (``inf``)."""
    informed = result.informed
    head = ["plant", "seed", *PLANT_FIELDS, "target_angle_deg"]
    head += [f"measured_{k}" for k in PLANT_FIELDS] if informed else []
    head += ["horizon_s", "lp_limit_s"]
    names = list(result.time_to_usable)
    for n in names:
        head += [f"{n}_time_to_usable", f"{n}_ratio"]
    with Path(path).open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(head)
        for i, p in enumerate(result.plants):
            row = [
                p.index,
                p.seed,
                *(getattr(p.params, k) for k in PLANT_FIELDS),
                math.degrees(p.target_angle),
            ]
            if informed:
                row += [getattr(p.measured, k) if p.measured is not None else "" for k in PLANT_FIELDS]
            row += [p.horizon, p.limit]
            for n in names:
                t = result.time_to_usable[n][i]
                row += ["" if t is None else t, "inf" if t is None else t / p.limit]
            w.writerow(row)


def plot_ratios(result: PerPlantResult, path: Path) -> Path:
    """The ECDF of each controller's ratios (log scale; a curve ends at its usable fraction, the
    plants never usable are off the right edge)."""
    from agents.evaluation import _pyplot

    plt = _pyplot()
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator, ScalarFormatter

    fig, ax = plt.subplots(figsize=(8, 5))
    n = len(result.plants)
    finite = np.concatenate([result.ratios(name) for name in result.time_to_usable])
    finite = finite[np.isfinite(finite)]
    for name in result.time_to_usable:
        r = np.sort(result.ratios(name))
        fin = r[np.isfinite(r)]
        label = f"{name} ({fin.size}/{n} usable)"
        if fin.size:
            ax.step(
                np.r_[fin[0], fin],
                np.r_[0.0, np.arange(1, fin.size + 1) / n],
                where="post",
                label=label,
                lw=1.3,
            )
        else:
            ax.plot([], [], label=label)
    ax.axvline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xscale("log")
    lo, hi = (min(1.0, finite.min()), max(1.0, finite.max())) if finite.size else (1.0, 1.0)
    ticks = [t for t in PLOT_TICKS if lo / 1.2 <= t <= hi * 1.2]
    ax.set_xlim(lo / 1.1, hi * 1.1)
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("time_to_usable / the plant's LP limit")
    ax.set_ylabel("fraction of plants")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3, which="both")
    ax.set_title(f"{result.env_id}, {n} plants, sensors: {result.sensors}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


__all__ = [
    "PER_PLANT_BASELINES",
    "RATIO_KEYS",
    "PerPlantResult",
    "Plant",
    "check_policy",
    "design_baseline",
    "design_params",
    "draw_plants",
    "evaluate_plants",
    "format_ratio_table",
    "is_per_plant",
    "per_plant_env_ids",
    "per_plant_report",
    "plant_limit",
    "plot_ratios",
    "sensor_kwargs",
    "summarise",
    "write_plants_csv",
    "write_report",
]
