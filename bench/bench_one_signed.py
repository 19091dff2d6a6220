"""How fast a plan that never reverses its torque can be (issue 20: what the from-scratch policies miss).

PPO from scratch finds a smooth one-signed manoeuvre: its start-up never brakes (its smallest command
about 0.10 ``M_max``) and its stop never drives forward again (its largest about 0.17 ``M_max``),
where the LP plan counter-pulses (docs/experiments.md, "Probes on the stop, manual mode and SAC").
This benchmark asks whether that class of manoeuvre is what holds the policies back: the LP limit of
plans whose commands keep to one side (:attr:`~crane_env.limit.plan.PlanLimits.command_range`), on
the nominal plant, against the unrestricted LP limit. If the one-signed limit were at the policies'
1.2-1.3x, no learner of that class could do better; where it is well below, the gap is the learner's.

    python bench/bench_one_signed.py [--json bench/results_one_signed.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

#: The bounds compared, per task: ``(low, high)`` in units of ``M_max``; ``"M0"`` stands for the resisting
#: torque's ``M0 / M_max`` (the command that holds the speed). (Not ``(M0, 1)`` on the start-up: its
#: plan must end holding ``M0``, on that bound, and HiGHS then reports some lengths as unsolved.)
CASES = {
    "start": [(0.1, 1.0), (0.05, 1.0), (0.0, 1.0), (-0.1, 1.0)],
    "stop": [(-1.0, "M0"), (-1.0, 0.17), (-1.0, 0.3), (-1.0, 0.4)],
}


def table() -> list[dict]:
    """One row per task and bound: the plan's length [s] and its ratio to the task's LP limit."""
    from crane_env.limit.plan import PlanLimits
    from crane_env.limit.search import lp_plan
    from crane_env.params import CraneParams

    p = CraneParams()
    m0 = p.M0 / p.M_max
    rows = []
    for task, bounds in CASES.items():
        limit = lp_plan(p, task=task).seconds
        rows.append({"task": task, "low": -1.0, "high": 1.0, "seconds": limit, "ratio": 1.0})
        for low, high in bounds:
            low, high = (m0 if v == "M0" else v for v in (low, high))
            plan = lp_plan(p, task=task, limits=PlanLimits(command_range=(low, high)))
            ratio = plan.seconds / limit
            rows.append({"task": task, "low": low, "high": high, "seconds": plan.seconds, "ratio": ratio})
    return rows


def main(argv: list[str] | None = None) -> int:
    """Print the table (and write it as JSON with ``--json``)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path, default=None, help="write the rows here")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    rows = table()
    print("| task | commands within [M_max] | plan [s] | / LP limit |\n|---|---|---:|---:|")
    for r in rows:
        print(f"| {r['task']} | [{r['low']:.3f}, {r['high']:.3f}] | {r['seconds']:.2f} | {r['ratio']:.3f} |")
    print(f"({time.perf_counter() - t0:.1f} s)")
    if args.json is not None:
        out = {"rows": rows, "command": "python bench/bench_one_signed.py"}
        args.json.write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    from agents.cli import run_main

    raise SystemExit(run_main("bench_one_signed.py", main))
