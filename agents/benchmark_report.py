"""The report of the benchmark across algorithms (:mod:`agents.benchmark`): the table and the figure.

* :func:`summarise` -- per algorithm and env, over the seeds: the interquartile mean of the ratio
  ``time_to_usable / LP limit`` with its bootstrap 95 % confidence interval (rliable's protocol:
  :func:`agents.reporting.bootstrap_ci`; an algorithm on several envs also gets the IQM of all its
  runs with the stratified bootstrap, :func:`agents.reporting.stratified_bootstrap_ci`), the usable
  fraction of the seeds, the training wall time and env steps/s, and the env steps and wall time to
  the first usable policy (medians over the seeds that had one);
* :func:`format_table` -- that as Markdown (``docs/benchmark.md``), with the classical baselines;
* :func:`plot_curves` -- the learning curves, the ratio against env steps and against wall time
  (``docs/benchmark.png``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.reporting import bootstrap_ci, stratified_bootstrap_ci

#: The aggregate row's env column (an algorithm's runs on every env it was run on).
ALL_ENVS = "all envs (stratified)"


def _median(values: Sequence[float | None]) -> float | None:
    vals = [float(v) for v in values if v is not None]
    return float(np.median(vals)) if vals else None


def summarise(rows: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """One summary per (algorithm, env, budget) of the result rows, in the order they first come, and
    per algorithm run on more than one env its aggregate (env :data:`ALL_ENVS`).

    Returns:
        dicts of ``algo``, ``env``, ``budget``, ``seeds``, ``ratio`` (``{value, ci_low, ci_high, n}``),
        ``usable_fraction``, ``wall_time_s``, ``steps_per_s``, ``first_usable_steps``,
        ``first_usable_wall_s`` (``None``: no seed was usable), ``n_usable``.
    """
    cells: dict[tuple, list[Mapping[str, Any]]] = {}
    for r in rows:
        cells.setdefault((r["algo"], r["env"], r["budget"]), []).append(r)
    out = []
    for (algo, env, budget), runs in cells.items():
        out.append(_cell(algo, env, budget, runs, bootstrap_ci([r["ratio"] for r in runs])))
    by_algo: dict[str, list[list[Mapping[str, Any]]]] = {}
    for (algo, _, _), runs in cells.items():
        by_algo.setdefault(algo, []).append(runs)
    for algo, groups in by_algo.items():
        if len(groups) > 1:
            ci = stratified_bootstrap_ci([[r["ratio"] for r in g] for g in groups])
            out.append(_cell(algo, ALL_ENVS, None, [r for g in groups for r in g], ci))
    return out


def _cell(algo: str, env: str, budget: int | None, runs: Sequence[Mapping[str, Any]], ci) -> dict[str, Any]:
    usable = [r for r in runs if r["usable"]]
    return {
        "algo": algo,
        "env": env,
        "budget": budget,
        "seeds": sorted(r["seed"] for r in runs),
        "ratio": ci,
        "usable_fraction": len(usable) / len(runs),
        "n_usable": len(usable),
        "wall_time_s": _median([r["wall_time_s"] for r in runs]),
        "steps_per_s": _median([r["steps_per_s"] for r in runs]),
        "first_usable_steps": _median([r["first_usable_steps"] for r in runs]),
        "first_usable_wall_s": _median([r["first_usable_wall_s"] for r in runs]),
    }


def _num(v: float | None, spec: str = ".2f") -> str:
    if v is None:
        return "-"
    return "inf" if math.isinf(v) else format(v, spec)


def format_table(summary: Sequence[Mapping[str, Any]], baselines: Sequence[Mapping[str, Any]] = ()) -> str:
    """The Markdown table of :func:`summarise` (and the classical ``baselines`` rows of
    :func:`agents.benchmark.baseline_row`)."""
    lines = [
        "| algorithm | env | budget [env steps] | seeds | ratio IQM [95 % CI] | usable | wall time [s] "
        "| env steps/s | env steps to first usable | wall time to first usable [s] |",
        "|---|---|---:|---:|---|---:|---:|---:|---:|---:|",
    ]
    for s in summary:
        ci = s["ratio"]
        lines.append(
            f"| {s['algo']} | {s['env']} | {_num(s['budget'], 'd')} | {len(s['seeds'])} "
            f"| {_num(ci['value'])} [{_num(ci['ci_low'])}, {_num(ci['ci_high'])}] "
            f"| {s['n_usable']}/{len(s['seeds'])} | {_num(s['wall_time_s'], '.0f')} "
            f"| {_num(s['steps_per_s'], '.0f')} | {_num(s['first_usable_steps'], '.0f')} "
            f"| {_num(s['first_usable_wall_s'], '.0f')} |"
        )
    for b in baselines:
        lines.append(
            f"| {b['baseline']} (classical) | {b['env']} | - | - | {_num(b['ratio'])} "
            f"| {b['usable_fraction']:.0%} of {b['n_cases']} cases | - | - | - | - |"
        )
    return "\n".join(lines)


def plot_curves(rows: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """The learning curves, one line per run (a colour per algorithm): the ratio (log scale; a
    never-usable evaluation leaves a gap) against env steps (left) and wall time (right), a row per env.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    envs = list(dict.fromkeys(r["env"] for r in rows))
    algos = list(dict.fromkeys(r["algo"] for r in rows))
    colors = {a: f"C{i % 10}" for i, a in enumerate(algos)}
    fig, axes = plt.subplots(max(1, len(envs)), 2, figsize=(11, 3.2 * max(1, len(envs))), squeeze=False)
    for (ax_steps, ax_wall), env in zip(axes, envs, strict=False):
        seen = set()
        for r in (r for r in rows if r["env"] == env):
            y = np.array([v if math.isfinite(v) else np.nan for v in r["curve"]["ratio"]], dtype=float)
            label = None if r["algo"] in seen else r["algo"]
            seen.add(r["algo"])
            for ax, x in ((ax_steps, r["curve"]["steps"]), (ax_wall, r["curve"]["wall_s"])):
                ax.plot(x, y, "o-", ms=3, lw=1, color=colors[r["algo"]], label=label)
        for ax, xlabel in ((ax_steps, "env steps"), (ax_wall, "wall time [s]")):
            ax.axhline(1.0, color="k", ls=":", lw=1)
            if ax.has_data() and np.isfinite(ax.dataLim.y0) and ax.dataLim.y0 > 0:
                ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("time_to_usable / LP limit")
            ax.set_title(env, fontsize=9)
            ax.grid(alpha=0.3)
        ax_steps.legend(fontsize=8)
    fig.suptitle("learning curves: ratio to the LP limit (1 = the limit; a gap: never usable)")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_report(
    results: Mapping[str, Any], markdown: Path, figure: Path, command: str = "bench/bench_algorithms.py"
) -> str:
    """``markdown`` (the table of every run in ``results``, :func:`format_table`) and ``figure``
    (:func:`plot_curves`); returns the table."""
    rows = list(results["runs"].values())
    table = format_table(summarise(rows), list(results["baselines"].values()))
    markdown, figure = Path(markdown), Path(figure)
    try:
        shown = figure.resolve().relative_to(markdown.resolve().parent)
    except ValueError:
        shown = figure.resolve()
    text = (
        "# The benchmark across algorithms\n\n"
        f"Written by `{command}` (`bench/results_algorithms.json` has every run and its learning curve).\n"
        "Each run trains from scratch (spec §11: no demonstration starts, kick-start or residual base; "
        "the env's own reward) at a fixed budget of env steps and is scored by its last evaluation's "
        "`ratio = time_to_usable / LP limit` (1 is the optimum, `inf` never usable; the IQM over the "
        "evaluation cases of a randomised env or of several target angles). Over the seeds: the "
        "interquartile mean with its percentile-bootstrap 95 % confidence interval (rliable's "
        "protocol; the `all envs` rows pool an algorithm's envs with the stratified bootstrap), the "
        "seeds whose policy is usable, the median training wall time (evaluations included) and env "
        "steps/s, and the median env steps and wall time to the first usable evaluation over the seeds "
        "that had one. The classical rows are the baselines on the same evaluation cases.\n\n"
        f"{table}\n\n![learning curves]({shown})\n"
    )
    markdown.parent.mkdir(parents=True, exist_ok=True)
    markdown.write_text(text)
    if rows:
        plot_curves(rows, figure)
    return table
