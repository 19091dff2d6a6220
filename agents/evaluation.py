"""The one rollout loop that evaluates every controller, and the reports built on it.

* :func:`evaluate_controller` -- one episode of a controller (SB3 model or classical) on a plant,
  through the env of its task (:class:`crane_env.env.SlewCraneEnv` and the stop's and the move's)
  with every RK4 substep recorded, scored by :func:`crane_env.metrics.yardsticks` (spec §4, §8). The
  direct-on-line start, which is not torque-commanded, brings its own rollout
  (:meth:`agents.base.Controller.rollout`) and is scored by the same function.
* :func:`run_evaluation` -- several controllers on one plant: ``metrics.json``, ``metrics.md`` and
  overlay plots in a folder (what ``evaluate.py`` and ``train.py`` write).
* :func:`sweep` -- a robustness grid over ``m, l, l1, rho``: the controllers stay as designed
  (for the nominal plant, as in practice) while the plant changes; ``sweep.csv`` and plots.

Plots use matplotlib's Agg backend, imported only when plotting.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from crane_env import CONTROL_DT, DEFAULT_PARAMS, CraneParams, Rollout
from crane_env import metrics as mt
from crane_env.core.step import SEGMENT_GAP_KEYS

#: The plant parameters of the robustness sweep and the default factors on their nominal values.
SWEEP_PARAMS = ("m", "l", "l1", "rho")
SWEEP_FACTORS = (0.6, 0.8, 0.9, 1.1, 1.2, 1.4)
#: Channels overlaid in the plots: (Rollout field, axis label, scale to plotted unit, file stem).
PLOT_CHANNELS = (
    ("beta_d", "crane speed beta' [rad/s]", 1.0, "speed"),
    ("nu1", "gripper rope nu1 [rad]", 1.0, "nu1"),
    ("nu", "payload rope nu [rad]", 1.0, "nu"),
    ("d_p", "payload offset d_p [m]", 1.0, "d_p"),
    ("M", "drive torque M [kN m]", 1e-3, "drive_torque"),
    ("Mc", "elastic torque Mc [kN m]", 1e-3, "elastic_torque"),
)
DEFAULT_ENV_ID = "SlewCrane-v1"
#: The last ``info``'s keys an env may state its optimality gap by (spec §11: the ``-v1`` ids).
OWN_GAP_KEYS = SEGMENT_GAP_KEYS  # (limit_s, ratio; manual mode's settle_ratio_median, _p90 too)


def env_task(env_id: str):
    """The task of a registered SlewCrane env id (``ValueError`` for an id that is not one)."""
    import gymnasium as gym

    import crane_env  # noqa: F401  (registers the envs)
    from crane_env.tasks import make_task

    try:
        spec = gym.spec(env_id)
    except Exception:  # noqa: BLE001 - gymnasium raises its own errors for unknown ids
        raise ValueError(f"unknown env id {env_id!r}; choose from {', '.join(env_ids())}") from None
    if not str(spec.entry_point).startswith("crane_env."):
        raise ValueError(f"{env_id!r} is not a SlewCrane env; choose from {', '.join(env_ids())}")
    return make_task(spec.kwargs.get("task", "start"))


def nominal_env_id(env_id: str) -> str:
    """The nominal env of ``env_id``'s task in ``env_id``'s version (``SlewCraneRandom-v1`` ->
    ``SlewCrane-v1``: the env that runs a given plant)."""
    version = env_id.rsplit("-", 1)[-1]
    task = env_task(env_id)
    return task.in_version(task.env_id, version)


def env_ids() -> list[str]:
    """The registered SlewCrane env ids (each task's, its ``Random`` and its ``Informed`` version):
    those with the aligned reward (spec §11: the ``-v1`` ids, manual mode's ``-v0``), then the
    deprecated ``-v0`` ones."""
    from crane_env.tasks import TASKS

    ids = {i: kw for t in TASKS.values() for v in t.env_versions() for i, kw in t.versioned_ids(v).items()}
    return sorted(ids, key=lambda i: ids[i].get("reward") == "v0")  # (stable: the aligned ones first)


# --------------------------------------------------------------------------- one rollout
def make_env(params: CraneParams | None, horizon: float, env_id: str = DEFAULT_ENV_ID, **env_kwargs):
    """The evaluation env: ``env_id`` over ``horizon`` s with every RK4 substep recorded."""
    import gymnasium as gym

    import crane_env.env  # noqa: F401  (registers the envs)

    steps = round(horizon / CONTROL_DT)
    if steps < 1 or abs(steps * CONTROL_DT - horizon) > 1e-9 * max(1.0, horizon):
        raise ValueError(f"horizon must be a positive multiple of {CONTROL_DT} s, got {horizon!r}")
    kwargs = dict(env_kwargs)
    if params is not None:
        kwargs["params"] = params
    return gym.make(env_id, episode_seconds=horizon, max_episode_steps=steps, record_substeps=True, **kwargs)


def evaluate_controller(
    controller,
    params: CraneParams | None = None,
    horizon: float = mt.HORIZON,
    *,
    env_id: str = DEFAULT_ENV_ID,
    seed: int | None = None,
    options: Mapping[str, Any] | None = None,
    **env_kwargs,
) -> tuple[Rollout, dict[str, float | None]]:
    """One episode of ``controller`` on the plant ``params``: its rollout and the task's yardsticks
    (spec §4, §8; ``options``: the reset's, e.g. the move's ``{"target_angle": 90}``).

    The loop is SB3's: ``action, state = controller.predict(obs, state, episode_start, deterministic=True)``
    until the episode ends (``horizon`` s, or early if the env terminates it).

    Args:
        controller: anything with SB3's ``predict``; a ``rollout(params, horizon)`` method returning
            a :class:`~crane_env.Rollout` (the direct start) replaces the env loop.
        params: the plant (the env's default when ``None``; the base of the draws for a random env).
        env_id: ``SlewCrane-v0`` or ``SlewCraneRandom-v0`` (whose reset draws the plant from ``seed``).

    Returns:
        the rollout (every RK4 substep) and :func:`crane_env.metrics.yardsticks` of it, with the
        episode's ``limit_s`` and ``ratio`` when the env's last ``info`` states them (the ``-v1`` ids).
    """
    env = make_env(params, horizon, env_id, **env_kwargs)
    info: Mapping[str, Any] = {}
    try:
        obs, _ = env.reset(seed=seed, options=None if options is None else dict(options))
        base = env.unwrapped
        plant, target = base.params, base.target_speed
        own = getattr(controller, "rollout", None)
        rollout = own(plant, horizon) if callable(own) else None
        if rollout is None:
            state, start = None, np.ones((1,), dtype=bool)
            done = False
            while not done:
                action, state = controller.predict(obs, state=state, episode_start=start, deterministic=True)
                obs, _, terminated, truncated, info = env.step(
                    np.asarray(action, dtype=np.float32).reshape(env.action_space.shape)
                )
                start = np.zeros((1,), dtype=bool)
                done = terminated or truncated
            rollout = base.rollout()
        task = base.task.for_episode(base.course)  # (manual mode's: the episode's profile)
    finally:
        env.close()
    m = mt.yardsticks(rollout, plant, target, task=task, theta=base.target_angle)
    # the env's optimality gap (spec §11), JSON-ready as the yardsticks (never usable: None)
    m.update({k: float(info[k]) if math.isfinite(info[k]) else None for k in OWN_GAP_KEYS if k in info})
    return rollout, m


def _mean_metrics(runs: Sequence[dict[str, float | None]]) -> dict[str, float | None]:
    """Mean of each yardstick over episodes (over the episodes where it is defined), plus
    ``usable_fraction``."""
    out: dict[str, float | None] = {}
    for key in runs[0]:
        vals = [r[key] for r in runs if r.get(key) is not None]
        out[key] = float(np.mean(vals)) if vals else None
    out["usable_fraction"] = float(np.mean([r["time_to_usable"] is not None for r in runs]))
    return out


# --------------------------------------------------------------------------- reports
def _units() -> dict[str, str]:
    """Every task's yardsticks with their units (the start-up's first)."""
    from crane_env.tasks import TASKS

    out: dict[str, str] = {}
    for task in TASKS.values():
        out.update(mt.metric_units(task()))
    return out


def format_table(results: Mapping[str, Mapping[str, Any]], keys: Sequence[str] | None = None) -> str:
    """A markdown table, one row per controller, one column per yardstick (with units)."""
    units = _units()
    first = next(iter(results.values()), {})
    keys = list(
        keys
        or [k for k in first if k in units]
        or [k for k in units if any(k in r for r in results.values())]
    )
    extra = sorted({k for r in results.values() for k in r} - set(keys) - set(units))
    keys += extra
    head = ["controller"] + [f"{k} [{units[k]}]" if k in units else k for k in keys]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + ["---:"] * len(keys)) + "|"]
    for name, row in results.items():
        lines.append("| " + " | ".join([name] + [_fmt(row.get(k)) for k in keys]) + " |")
    return "\n".join(lines)


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    v = float(v)
    if not math.isfinite(v):
        return "—"
    if v == 0 or 1e-3 <= abs(v) < 1e5:
        return f"{v:.4g}" if abs(v) < 1 else f"{v:.2f}" if abs(v) < 100 else f"{v:.0f}"
    return f"{v:.3g}"


#: Report titles per task.
TITLES = {
    "start": "Start-up yardsticks (spec §4)",
    "stop": "Stop yardsticks (spec §8)",
    "move": "Move yardsticks (spec §8)",
}


def write_metrics(
    results: Mapping[str, Mapping[str, Any]], out_dir: Path, note: str = "", task: str = "start"
) -> None:
    """``metrics.json`` (``{controller: {metric: value}}``, SI units, null = undefined) and ``metrics.md``."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(results, indent=2) + "\n")
    md = f"# {TITLES.get(task, task)}\n\n" + (note + "\n\n" if note else "") + format_table(results) + "\n"
    (out_dir / "metrics.md").write_text(md)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_rollouts(rollouts: Mapping[str, Rollout], out_dir: Path, max_points: int = 8000) -> list[Path]:
    """PNGs overlaying every controller's channels (:data:`PLOT_CHANNELS`), one per channel plus
    ``overview.png``."""
    plt = _pyplot()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []

    def draw(ax, field, label, scale):
        for name, r in rollouts.items():
            step = max(1, r.t.size // max_points)
            ax.plot(r.t[::step], getattr(r, field)[::step] * scale, label=name, lw=1.0)
        ax.set_ylabel(label)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)

    for field, label, scale, stem in PLOT_CHANNELS:
        fig, ax = plt.subplots(figsize=(8, 4))
        draw(ax, field, label, scale)
        ax.legend(fontsize=8, ncol=2)
        fig.tight_layout()
        paths.append(out_dir / f"{stem}.png")
        fig.savefig(paths[-1], dpi=110)
        plt.close(fig)
    fig, axes = plt.subplots(3, 2, figsize=(13, 10), sharex=True)
    for ax, (field, label, scale, _) in zip(axes.ravel(), PLOT_CHANNELS, strict=True):
        draw(ax, field, label, scale)
    axes[0, 0].legend(fontsize=8, ncol=2)
    fig.tight_layout()
    paths.append(out_dir / "overview.png")
    fig.savefig(paths[-1], dpi=100)
    plt.close(fig)
    return paths


def run_evaluation(
    controllers: Mapping[str, Any],
    params: CraneParams | None = None,
    out_dir: str | Path | None = None,
    horizon: float = mt.HORIZON,
    *,
    env_id: str = DEFAULT_ENV_ID,
    episodes: int = 1,
    seed: int = 0,
    plots: bool = True,
    note: str = "",
    options: Mapping[str, Any] | None = None,
    **env_kwargs: Any,
) -> dict[str, dict[str, float | None]]:
    """Evaluate ``controllers`` (``{name: controller}``) on one plant and write the report to ``out_dir``
    (``options``: every episode's reset options, e.g. the move's target angle; ``env_kwargs``: the
    env's other arguments, e.g. ``sensors="realistic"``).

    With a randomised ``env_id`` and ``episodes > 1`` each episode draws a plant (seeds
    ``seed, seed+1, ...``, the same draws for every controller) and the yardsticks are averaged
    (``time_to_usable`` over the episodes that reached it, plus ``usable_fraction``). The plots
    show the first episode. On the deterministic ``SlewCrane-v0`` every episode is the same,
    so one is run.

    Returns:
        ``{controller: {metric: value}}`` as written to ``metrics.json``.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    import gymnasium as gym

    import crane_env.env  # noqa: F401

    spec = gym.spec(env_id)
    randomized = bool(spec.kwargs.get("randomize", False))
    n_ep = episodes if randomized else 1
    results: dict[str, dict[str, float | None]] = {}
    rollouts: dict[str, Rollout] = {}
    for name, ctrl in controllers.items():
        runs = []
        for k in range(n_ep):
            r, m = evaluate_controller(
                ctrl, params, horizon, env_id=env_id, seed=seed + k, options=options, **env_kwargs
            )
            runs.append(m)
            if k == 0:
                rollouts[name] = r
        results[name] = runs[0] if n_ep == 1 else _mean_metrics(runs)
    if out_dir is not None:
        if n_ep > 1:
            note = (
                note + " " if note else ""
            ) + f"Means over {n_ep} episodes of {env_id} (seeds {seed}..{seed + n_ep - 1})."
        write_metrics(results, Path(out_dir), note, env_task(env_id).name)
        if plots:
            plot_rollouts(rollouts, Path(out_dir))
    return results


# --------------------------------------------------------------------------- robustness sweep
def sweep_plants(
    nominal: CraneParams = DEFAULT_PARAMS,
    names: Iterable[str] = SWEEP_PARAMS,
    factors: Iterable[float] = SWEEP_FACTORS,
) -> list[tuple[str, float, CraneParams]]:
    """The grid: the nominal plant, then each parameter in ``names`` alone scaled by each factor.

    Returns:
        ``[(parameter, factor, plant)]``, starting with ``("nominal", 1.0, nominal)``.
    """
    grid = [("nominal", 1.0, nominal)]
    for name in names:
        for f in factors:
            f = float(f)
            if f != 1.0:
                grid.append((name, f, nominal.replace(**{name: getattr(nominal, name) * f})))
    return grid


def sweep(
    controllers: Mapping[str, Any],
    out_dir: str | Path | None = None,
    nominal: CraneParams = DEFAULT_PARAMS,
    horizon: float = mt.HORIZON,
    *,
    names: Iterable[str] = SWEEP_PARAMS,
    factors: Iterable[float] = SWEEP_FACTORS,
    plots: bool = True,
    progress: Callable[[str], None] | None = None,
    env_id: str = DEFAULT_ENV_ID,
    options: Mapping[str, Any] | None = None,
    seed: int = 0,
    **env_kwargs: Any,
) -> list[dict[str, Any]]:
    """Run every controller, as designed, on every plant of :func:`sweep_plants` (``env_kwargs``: the
    env's, e.g. its sensors; ``seed``: every episode's reset seed, that of the sensor noise).

    Writes ``sweep.csv`` (one row per controller and plant) and ``sweep_time_to_usable.png``,
    ``sweep_residual_sway.png`` to ``out_dir``.

    Returns:
        the rows: ``controller, param, factor``, the swept parameters' values, the yardsticks.
    """
    names = tuple(names)
    rows: list[dict[str, Any]] = []
    for param, factor, plant in sweep_plants(nominal, names, factors):
        if progress is not None:
            progress(f"sweep: {param} x{factor:g}")
        for cname, ctrl in controllers.items():
            _, m = evaluate_controller(
                ctrl, plant, horizon, env_id=env_id, seed=seed, options=options, **env_kwargs
            )
            rows.append(
                {
                    "controller": cname,
                    "param": param,
                    "factor": factor,
                    **{n: getattr(plant, n) for n in names},
                    **m,
                }
            )
    if out_dir is not None:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        with (out_dir / "sweep.csv").open("w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows({k: ("" if v is None else v) for k, v in r.items()} for r in rows)
        if plots:
            plot_sweep(rows, out_dir, names, horizon)
    return rows


def sweep_summary(rows: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, float | None]]:
    """Per controller: fraction of plants usable, worst and median ``time_to_usable``, worst residual
    offset."""
    out: dict[str, dict[str, float | None]] = {}
    for c in dict.fromkeys(r["controller"] for r in rows):
        mine = [r for r in rows if r["controller"] == c]
        ttu = [r["time_to_usable"] for r in mine if r["time_to_usable"] is not None]
        out[c] = {
            "usable_fraction": len(ttu) / len(mine),
            "median_time_to_usable": float(np.median(ttu)) if ttu else None,
            "worst_time_to_usable": max(ttu) if len(ttu) == len(mine) else None,
            "worst_residual_offset": max(max(r["residual_d_g"], r["residual_d_p"]) for r in mine),
        }
    return out


def plot_sweep(
    rows: Sequence[Mapping[str, Any]], out_dir: Path, names: Sequence[str], horizon: float
) -> list[Path]:
    """``time_to_usable`` (not reached drawn at the horizon) and residual offset against each swept factor."""
    plt = _pyplot()
    controllers = list(dict.fromkeys(r["controller"] for r in rows))
    nominal = {r["controller"]: r for r in rows if r["param"] == "nominal"}
    paths = []
    for key, label, fname, log in (
        (
            "time_to_usable",
            "time_to_usable [s] (not reached: at the horizon)",
            "sweep_time_to_usable.png",
            False,
        ),
        (
            "residual_offset",
            "residual offset max(d_g, d_p) over the last 10 s [m]",
            "sweep_residual_sway.png",
            True,
        ),
    ):
        fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 4), sharey=True)
        for ax, pname in zip(np.atleast_1d(axes), names, strict=True):
            for c in controllers:
                pts = sorted(
                    [(r["factor"], r) for r in rows if r["controller"] == c and r["param"] == pname]
                    + [(1.0, nominal[c])],
                    key=lambda x: x[0],
                )
                xs = [f for f, _ in pts]
                if key == "time_to_usable":
                    ys = [horizon if r[key] is None else r[key] for _, r in pts]
                else:
                    ys = [max(r["residual_d_g"], r["residual_d_p"]) for _, r in pts]
                ax.plot(xs, ys, marker="o", ms=3, label=c)
            ax.set_xlabel(f"{pname} / nominal")
            ax.grid(alpha=0.3)
            if log:
                ax.set_yscale("log")
                ax.axhline(mt.OFFSET_TOL, color="k", ls="--", lw=0.8)
        np.atleast_1d(axes)[0].set_ylabel(label)
        np.atleast_1d(axes)[0].legend(fontsize=8)
        fig.tight_layout()
        paths.append(Path(out_dir) / fname)
        fig.savefig(paths[-1], dpi=100)
        plt.close(fig)
    return paths
