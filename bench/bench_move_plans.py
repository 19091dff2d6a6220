"""The move's plan per target angle (``PlanLimits.free_ends``) against the plain LP, on the nominal plant.

    python bench/bench_move_plans.py                      # free_ends 12 s, 30 45 60 75 90 120 180 degrees
    python bench/bench_move_plans.py --free-ends 8 --angles 30 90

Measures, in one process:

* the table (:func:`agents.baselines.optimal._farthest`): the wall time to fill it for every plan
  length of the 15-180 degree moves (the first ``free_ends`` plans of a training pay it);
* per angle: the ``free_ends`` plan's length against the LP limit (``lp_steps``, the plain LP's
  bisection, timed), the design time of a new target once the table is filled (the angle plus
  0.37 degrees, not cached), the plan's terminal error, its peak speed over ``omega*`` on the
  design plant and its total variation against the plain LP plan's.

Writes ``bench/results_move_plans.json`` and prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--free-ends", type=float, default=12.0, help="PlanLimits.free_ends [s]")
    ap.add_argument("--angles", type=float, nargs="+", default=[30, 45, 60, 75, 90, 120, 180])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_move_plans.json")
    args = ap.parse_args(argv)

    import numpy as np

    from agents.baselines.lqr import Reference
    from agents.baselines.optimal import PlanLimits, _farthest, lp_plan, lp_steps
    from crane_env import CONTROL_DT, N_SUBSTEPS
    from crane_env import DEFAULT_PARAMS as P
    from crane_env.tasks import make_task

    move, limits, w = make_task("move"), PlanLimits(free_ends=args.free_ends), P.omega_star
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    k_lo = lp_steps(P, task=move, theta=math.radians(15.0), limits=limits)
    k_hi = lp_steps(P, task=move, theta=math.radians(180.0), limits=limits)
    for K in range(k_lo - 1, k_hi + 1):
        _farthest(P, w, CONTROL_DT, N_SUBSTEPS, limits, move, K)
    table_s = time.perf_counter() - t0

    def peak_and_tv(u: np.ndarray, theta: float) -> tuple[float, float]:  # (the plan's states: its reference)
        # (then rest, at the target)
        peak = Reference.simulate(P, u, w, CONTROL_DT, move, theta).x[:, 5].max()
        tv = np.abs(np.diff(np.r_[P.M0, u, P.M0])).sum() / P.M_max
        return float(peak / w), float(tv)

    rows = []
    for deg in args.angles:
        theta = math.radians(deg)
        t = time.perf_counter()
        # (a target not seen before)
        new = lp_plan(P, task=move, theta=math.radians(deg + 0.37), limits=limits)
        design_s = time.perf_counter() - t
        plan = lp_plan(P, task=move, theta=theta, limits=limits)
        t = time.perf_counter()
        lp = lp_plan(P, task=move, theta=theta)
        lp_s = time.perf_counter() - t
        peak, tv = peak_and_tv(plan.commands, theta)
        rows.append(
            {
                "angle_deg": deg,
                "plan_s": plan.seconds,
                "lp_limit_s": lp.seconds,
                "over_lp": plan.seconds / lp.seconds,
                "terminal_error": plan.terminal_error,
                "peak_speed_over_omega": peak,
                "total_variation": tv,
                "lp_total_variation": peak_and_tv(lp.commands, theta)[1],
                "design_new_target_s": design_s,
                "new_target_plan_s": new.seconds,
                "lp_plan_s_wall": lp_s,
            }
        )
    out = {
        "free_ends_s": args.free_ends,
        "table_fill_s": table_s,
        "table_lengths": [k_lo - 1, k_hi],
        "load_average_1min": load,
        "rows": rows,
    }
    print(
        f"free_ends {args.free_ends} s: table of plan lengths {k_lo - 1}-{k_hi} filled in {table_s:.1f} s "
        f"(load average {load:.2f})"
    )
    print(
        "| angle [deg] | plan [s] | LP limit [s] | / LP | terminal error | peak / omega* "
        "| total variation (LP's) | new target's design [s] | plain LP [s wall] |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['angle_deg']:g} | {r['plan_s']:.2f} | {r['lp_limit_s']:.2f} | {r['over_lp']:.3f} | "
            f"{r['terminal_error']:.1e} "
            f"| {r['peak_speed_over_omega']:.4f} | {r['total_variation']:.1f} "
            f"({r['lp_total_variation']:.1f}) "
            f"| {r['design_new_target_s']:.3f} | {r['lp_plan_s_wall']:.1f} |"
        )
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
