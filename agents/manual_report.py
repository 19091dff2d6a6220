"""Manual mode's evaluation (spec §10): every controller through the same operator profiles, judged per
segment against the segment's own LP limit.

``evaluate.py --env SlewCraneManual-v0 --episodes N --seed S`` (:func:`run_manual_evaluation`): the
profiles the env draws at the reset seeds ``S .. S+N-1`` (:func:`episode_profiles`), every controller
through each of them (:func:`agents.evaluation.evaluate_controller`, the one rollout loop, with the
profile fixed by the reset's options and the same seed), each segment's ``settle_time`` (the task's
:meth:`~crane_env.tasks.manual.ManualTask.segments`) against its limit
(:func:`crane_env.limit.segment_limit`: the LP from the steady state at the previous level to the one at
the new level). Written to the output folder:

* ``metrics.json`` / ``metrics.md``: per controller, over all segments of all episodes
  (:func:`summarise`), the median and 90th percentile of ``settle_time / limit`` (a segment never settled
  counts as infinitely slow, :func:`crane_env.metrics.percentile`; ``inf`` is ``null`` in the JSON and
  listed under the row's ``"infinite"`` key, ``∞`` in the table), the fraction of segments settled, the
  median settle time, the worst residual sway (over any segment's last second) and the peak elastic and
  drive torques (over all episodes);
* ``segments.csv``: one row per controller, episode and segment (:data:`SEGMENT_COLUMNS`;
  ``settle_time_s`` empty where the segment never settled; levels in units of ``omega*``);
* ``manual_<controller>.png``: the first episode's set-point, speed, sway and torques against time.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from crane_env import CraneParams, Rollout
from crane_env.limit import segment_limit
from crane_env.metrics import OFFSET_TOL, percentile
from crane_env.tasks.manual import ManualTask, Profile

from .evaluation import _fmt, _pyplot, evaluate_controller, make_env
from .reporting import json_row

#: The columns of ``segments.csv``.
SEGMENT_COLUMNS = ("controller", "episode", "segment", "level_from", "level_to", "limit_s", "settle_time_s")
#: The summary's yardsticks (:func:`summarise`) in reporting order, with units.
SUMMARY_UNITS: dict[str, str] = {
    "settle_ratio_median": "-",
    "settle_ratio_p90": "-",
    "settled_fraction": "-",
    "settle_time_median": "s",
    "residual_sway": "m",
    "peak_elastic_torque": "N m",
    "peak_drive_torque": "N m",
}
DEFAULT_ENV_ID = ManualTask.env_id


@dataclass
class ManualRun:
    """One controller through the episodes of a manual-mode evaluation.

    Attributes:
        segments: one dict per episode and segment: ``episode``, ``segment``, ``level_from``, ``level_to``
            (units of ``omega*``), ``limit_s``, ``settle_time_s`` (NaN: never settled), ``residual_sway_m``.
        yardsticks: the shared yardsticks of each episode (:func:`~agents.evaluation.evaluate_controller`'s).
        first: the first episode's rollout.
    """

    segments: list[dict[str, float]] = field(default_factory=list)
    yardsticks: list[dict[str, Any]] = field(default_factory=list)
    first: Rollout | None = None

    def ratios(self) -> np.ndarray:
        """``settle_time / limit`` per segment (``inf``: never settled)."""
        return np.array(
            [
                s["settle_time_s"] / s["limit_s"] if math.isfinite(s["settle_time_s"]) else math.inf
                for s in self.segments
            ]
        )


def episode_profiles(
    episodes: int, seed: int, params: CraneParams | None = None, env_id: str = DEFAULT_ENV_ID
) -> list[Profile]:
    """The operator profiles ``env_id`` draws at the reset seeds ``seed, seed+1, ...`` (spec §10)."""
    env = make_env(params, ManualTask.episode_seconds, env_id)
    try:
        out = []
        for e in range(episodes):
            env.reset(seed=seed + e)
            out.append(env.unwrapped.course)
        return out
    finally:
        env.close()


def evaluate_manual(
    controller: Any,
    profiles: Sequence[Profile],
    seed: int,
    params: CraneParams | None = None,
    env_id: str = DEFAULT_ENV_ID,
    **env_kwargs: Any,
) -> ManualRun:
    """``controller`` through ``profiles`` (episode ``e`` at the reset seed ``seed + e``, its profile fixed
    by the reset's options), each segment against its LP limit on the plant ``params`` (nominal by
    default)."""
    from crane_env import DEFAULT_PARAMS

    p = DEFAULT_PARAMS if params is None else params
    w = p.omega_star
    run = ManualRun()
    for e, profile in enumerate(profiles):
        rollout, ys = evaluate_controller(
            controller,
            params,
            ManualTask.episode_seconds,
            env_id=env_id,
            seed=seed + e,
            options={"profile": profile.pairs()},
            **env_kwargs,
        )
        run.yardsticks.append(ys)
        run.first = rollout if run.first is None else run.first
        for i, row in enumerate(ManualTask().for_episode(profile).segments(rollout, p, w, 0.0)):
            a, b = row["level_from"], row["level_to"]
            run.segments.append(
                {
                    "episode": e,
                    "segment": i,
                    "level_from": a,
                    "level_to": b,
                    "limit_s": segment_limit(p, a, b, w),
                    "settle_time_s": row["settle_time_s"],
                    "residual_sway_m": row["residual_sway_m"],
                }
            )
    return run


def summarise(run: ManualRun) -> dict[str, Any]:
    """The yardsticks of spec §10 over every segment of every episode of ``run`` (:data:`SUMMARY_UNITS`,
    then ``segments`` and ``episodes``): ratios ``inf`` where a segment in their share never settled."""
    ratios = run.ratios()
    settle = np.array([s["settle_time_s"] for s in run.segments])
    sway = [s["residual_sway_m"] for s in run.segments if math.isfinite(s["residual_sway_m"])]
    return {
        "settle_ratio_median": percentile(ratios, 50.0),
        "settle_ratio_p90": percentile(ratios, 90.0),
        "settled_fraction": float(np.isfinite(ratios).mean()),
        "settle_time_median": percentile(np.where(np.isfinite(settle), settle, np.inf), 50.0),
        "residual_sway": max(sway) if sway else math.nan,
        "peak_elastic_torque": max(y["peak_elastic_torque"] for y in run.yardsticks),
        "peak_drive_torque": max(y["peak_drive_torque"] for y in run.yardsticks),
        "segments": len(run.segments),
        "episodes": len(run.yardsticks),
    }


def _cell(v: Any) -> str:
    return "∞" if isinstance(v, float) and math.isinf(v) else _fmt(v)


def format_manual_table(summary: Mapping[str, Mapping[str, Any]]) -> str:
    """The markdown table of the summaries ``{controller: summarise(...)}``: one row per controller."""
    head = ["controller"] + [f"{k} [{u}]" for k, u in SUMMARY_UNITS.items()] + ["segments"]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join(["---"] + ["---:"] * (len(head) - 1)) + "|"]
    for name, row in summary.items():
        cells = [_cell(row[k]) for k in SUMMARY_UNITS] + [str(row["segments"])]
        lines.append("| " + " | ".join([name, *cells]) + " |")
    return "\n".join(lines)


def write_segments_csv(runs: Mapping[str, ManualRun], path: str | Path) -> Path:
    """``segments.csv``: one row per controller, episode and segment (:data:`SEGMENT_COLUMNS`)."""
    path = Path(path)
    with path.open("w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(SEGMENT_COLUMNS)
        for name, run in runs.items():
            for s in run.segments:
                settle = s["settle_time_s"]
                cells = [s[k] for k in SEGMENT_COLUMNS[1:-1]]
                out.writerow([name, *cells, f"{settle:.10g}" if math.isfinite(settle) else ""])
    return path


def plot_manual(name: str, rollout: Rollout, profile: Profile, params: CraneParams, path: Path) -> Path:
    """``path``: the set-point and the crane's speed (units of ``omega*``), the gripper's and the payload's
    offsets (with the 5 cm band) and the drive and elastic torques against time, one episode."""
    plt = _pyplot()
    w = params.omega_star
    t = rollout.t
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    axes[0].step(t, profile.level_at(t), where="post", color="k", lw=1.0, label="set-point w_op")
    axes[0].plot(t, rollout.beta_d / w, lw=1.0, label="crane speed beta'")
    axes[0].set_ylabel("speed / omega*")
    axes[1].plot(t, rollout.d_g, lw=1.0, label="gripper d_g")
    axes[1].plot(t, rollout.d_p, lw=1.0, label="payload d_p")
    for s in (-OFFSET_TOL, OFFSET_TOL):
        axes[1].axhline(s, color="k", ls="--", lw=0.7)
    axes[1].set_ylabel("sway [m]")
    axes[2].plot(t, rollout.M * 1e-3, lw=1.0, label="drive M")
    axes[2].plot(t, rollout.Mc * 1e-3, lw=1.0, label="elastic Mc")
    axes[2].set_ylabel("torque [kN m]")
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        for k in profile.starts[1:-1]:
            ax.axvline(k * profile.dt, color="grey", lw=0.5)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    steps = ", ".join(f"{d:.4g} s at {lv:g}" for d, lv in profile.pairs())
    axes[0].set_title(f"{name}: manual mode, set-point profile {steps} (omega*)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def run_manual_evaluation(
    controllers: Mapping[str, Any],
    params: CraneParams | None = None,
    out_dir: str | Path | None = None,
    *,
    env_id: str = DEFAULT_ENV_ID,
    episodes: int = 1,
    seed: int = 0,
    plots: bool = True,
    note: str = "",
    progress: Callable[[str], None] | None = None,
    **env_kwargs: Any,
) -> tuple[dict[str, dict[str, Any]], dict[str, ManualRun]]:
    """Every controller of ``controllers`` (``{name: controller}``) through the profiles drawn at the
    reset seeds ``seed .. seed+episodes-1`` on the plant ``params`` and, with ``out_dir``, the report
    (see the module docstring; ``env_kwargs``: the env's, e.g. ``sensors``).

    Returns:
        the summaries ``{controller: summarise(run)}`` (ratios may be ``inf``) and the runs.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    from crane_env import DEFAULT_PARAMS

    p = DEFAULT_PARAMS if params is None else params
    profiles = episode_profiles(episodes, seed, params, env_id)
    runs: dict[str, ManualRun] = {}
    for name, ctrl in controllers.items():
        if progress is not None:
            progress(f"manual: {name}")
        runs[name] = evaluate_manual(ctrl, profiles, seed, params, env_id, **env_kwargs)
    summary = {name: summarise(run) for name, run in runs.items()}
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(
            json.dumps({k: json_row(v) for k, v in summary.items()}, indent=2) + "\n"
        )
        seeds = f"{seed}..{seed + episodes - 1}"
        about = (
            f"{episodes} episode(s) of {env_id} (reset seeds {seeds}): every segment of every episode, "
            "settle_time against the segment's LP limit (from the steady state at the previous level to "
            "the one at the new level); a segment never settled counts as infinitely slow (∞ here, null in "
            'metrics.json and listed under its "infinite" key). Per segment: segments.csv.'
        )
        text = "# Manual mode yardsticks (spec §10)\n\n" + (note + "\n\n" if note else "") + about
        (out / "metrics.md").write_text(text + "\n\n" + format_manual_table(summary) + "\n")
        write_segments_csv(runs, out / "segments.csv")
        if plots:
            for name, run in runs.items():
                plot_manual(name, run.first, profiles[0], p, out / f"manual_{name}.png")
    return summary, runs
