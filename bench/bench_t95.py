"""What beating the direct start's ``t95`` costs: LP plans that reach 95 % speed first (spec §4).

    python bench/bench_t95.py        # writes bench/results_t95.json

The issue's bar asks a start that beats the direct start on every spec §4 yardstick and has
``time_to_usable`` within 1.5x the LP limit. ``t95`` is the *first* time ``beta' >= 0.95
omega*``. Every plan below is the LP limit (``agents.baselines.optimal.lp_plan``) under the
limits that beat the direct start's peak drive torque (command <= 0.95 ``M_max``) and its
dynamic factor (``|Mc|`` <= 0.95 of its peak), plus one speed limit:

- ``reach``: 95 % speed from the direct start's ``t95`` on, kept;
- ``touch``: 95 % speed at that time, after which the speed may fall again;
- ``touch`` + ``floor f``: ... but not below ``f omega*``;

and the highest floor (bisection) for which the plan is still within 1.5x the LP limit. Each
plan is then simulated (the ``optimal`` baseline with those limits) and judged by the yardsticks.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.baselines import make_baseline  # noqa: E402
from agents.baselines.optimal import OptimalPlan, PlanLimits, lp_limit, lp_plan  # noqa: E402
from agents.evaluation import evaluate_controller  # noqa: E402
from agents.rl import TARGET_OVER_LP  # noqa: E402
from crane_env import CONTROL_DT, CraneParams  # noqa: E402
from crane_env.metrics import beats  # noqa: E402


def judge(p: CraneParams, limits: PlanLimits, direct: dict, after: float) -> dict:
    """The plan under ``limits``, simulated: its yardsticks, what it loses to the direct start,
    and its lowest speed (fraction of ``omega*``) from ``after`` to the end of the plan."""
    ctrl = OptimalPlan(p, limits=limits)
    rollout, m = evaluate_controller(ctrl, p)
    window = (rollout.t >= after - 1e-9) & (rollout.t <= ctrl.plan.seconds)
    return {
        "limits": {k: v for k, v in vars(limits).items() if v is not None},
        "plan_s": ctrl.plan.seconds,
        "t95": m["t95"],
        "time_to_usable": m["time_to_usable"],
        "min_speed_after": float(rollout.beta_d[window].min() / p.omega_star),
        "loses_to_direct_on": [k for k, ok in beats(m, direct).items() if not ok],
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_t95.json")
    args = ap.parse_args(argv)

    p = CraneParams()
    limit, _ = lp_limit(p)
    target = TARGET_OVER_LP * limit
    _, direct = evaluate_controller(make_baseline("direct", p), p)
    when = math.floor(direct["t95"] / CONTROL_DT - 1e-9) * CONTROL_DT  # the last control step before it
    base = {"command": 0.95, "elastic": 0.95 * direct["peak_elastic_torque"]}
    cases = {
        "reach (kept)": PlanLimits(**base, reach=when),
        "touch": PlanLimits(**base, touch=when),
        **{f"touch, floor {f}": PlanLimits(**base, touch=when, floor=f) for f in (0.3, 0.5, 0.7)},
    }
    rows = {name: judge(p, lim, direct, when) for name, lim in cases.items()}
    lo, hi = 0.0, 0.95  # the plan with floor lo is within the target (touch alone is), hi is not
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        plan = lp_plan(p, limits=PlanLimits(**base, touch=when, floor=mid))
        lo, hi = (mid, hi) if plan.seconds <= target else (lo, mid)
    rows[f"touch, highest floor within {TARGET_OVER_LP}x"] = judge(
        p, PlanLimits(**base, touch=when, floor=lo), direct, when
    )

    print(
        f"LP limit {limit:.2f} s, target {TARGET_OVER_LP}x = {target:.2f} s; direct start t95 "
        f"{direct['t95']:.2f} s; "
        f"speed limits at {when:.2f} s"
    )
    print(
        "| plan | floor | time_to_usable [s] | / LP limit | t95 [s] | lowest speed after [omega*] "
        "| loses to direct on |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        ttu = r["time_to_usable"]
        floor = format(r["limits"]["floor"], ".3f") if "floor" in r["limits"] else "-"
        print(
            f"| {name} | {floor} "
            f"| {ttu:.2f} | {ttu / limit:.2f} | {r['t95']:.2f} | {r['min_speed_after']:.2f} "
            f"| {', '.join(r['loses_to_direct_on']) or '-'} |"
        )
    args.out.write_text(
        json.dumps({"lp_limit_s": limit, "target_s": target, "direct": direct, "plans": rows}, indent=2)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
