"""The classical baselines of the stop and the move on the nominal plant, next to the LP limit (not a test).

Every baseline of :mod:`agents.baselines` that supports the task, designed for and run on the nominal
plant through the task's env (:func:`agents.baselines.episodes.task_episode`, every RK4 substep, the
task's horizon): ``time_to_usable`` (spec §8), the residual sway (the larger of ``residual_d_g`` and
``residual_d_p``), the peak crane speed (the move's, in units of ``omega*``), and the LP limit
``lp_plan(...).seconds`` of the task. Prints a markdown table and writes
``bench/results_baselines_tasks.json``. Usage::

    python bench/bench_baselines_tasks.py [--angles 30 90 180] [--out bench/results_baselines_tasks.json]

The move's LP plan at 180 degrees takes ~15 s to solve; the whole run about a minute.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from agents.baselines import ALL_BASELINES, make_baseline, supports
from agents.baselines.episodes import task_episode
from agents.baselines.optimal import lp_plan
from crane_env import DEFAULT_PARAMS


def measure(task: str, deg: float | None) -> dict:
    """Every supporting baseline's figures on ``task`` (the move by ``deg`` degrees)."""
    p = DEFAULT_PARAMS
    theta = 0.0 if deg is None else math.radians(deg)
    out = {"lp_limit_s": lp_plan(p, task=task, theta=theta).seconds, "controllers": {}}
    for name in [n for n in ALL_BASELINES if supports(n, task)]:
        t0 = time.perf_counter()
        _, m = task_episode(make_baseline(name, p, task=task, theta=theta), task, deg, p)
        out["controllers"][name] = {
            "time_to_usable": m["time_to_usable"],
            "residual_sway_m": max(m["residual_d_g"], m["residual_d_p"]),
            "peak_speed_over_omega": None if "peak_speed" not in m else m["peak_speed"] / p.omega_star,
            "wall_s": round(time.perf_counter() - t0, 2),
        }
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--angles", type=float, nargs="+", default=[30.0, 90.0, 180.0], help="move targets [degrees]"
    )
    ap.add_argument("--out", type=Path, default=Path(__file__).with_name("results_baselines_tasks.json"))
    args = ap.parse_args(argv)
    if any(not (0.0 < a <= 360.0) for a in args.angles):
        ap.error("--angles must be in (0, 360] degrees")
    results = {"stop": measure("stop", None)}
    for a in args.angles:
        results[f"move_{a:g}"] = measure("move", a)
    fmt = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
    print(
        "| case | controller | time_to_usable [s] | LP limit [s] | ratio | residual sway [cm] "
        "| peak speed [omega*] |"
    )
    print("|---|---|---:|---:|---:|---:|---:|")
    for case, r in results.items():
        for name, c in r["controllers"].items():
            ttu = c["time_to_usable"]
            print(
                f"| {case} | {name} | {fmt(ttu, '.2f')} | {r['lp_limit_s']:.2f} | "
                f"{fmt(None if ttu is None else ttu / r['lp_limit_s'], '.2f')} | "
                f"{100 * c['residual_sway_m']:.2f} | "
                f"{fmt(c['peak_speed_over_omega'], '.4f')} |"
            )
    args.out.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
