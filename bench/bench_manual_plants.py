"""Manual mode on random plants with realistic sensors (spec §10, §9; not a test).

Every manual-mode baseline (and, with ``--model``, a trained policy) through the operator profile of
each of ``--plants`` plants that ``SlewCraneManualRandom-v0`` draws at the reset seeds ``--seed ..``
(held out: training never sees them), under the env's realistic sensors. Each segment is judged
against its own LP limit on its own plant (:func:`crane_env.limit.segment_limit`); the baselines
are designed for the nominal plant (``blind``, what a crane without a load cell has) and, for
``replan`` and ``lqr``, also for the true plant (``informed``). Pooled over every segment of every
plant: the median and 90th percentile of ``settle_time / limit``, the fraction settled, the worst
residual sway, the peak torques (:func:`agents.manual_report.summarise`).

    python bench/bench_manual_plants.py                      # 50 plants, ~2 min
    python bench/bench_manual_plants.py --plants 10 --model agents/models/ppo_SlewCraneManual-v0.zip

Writes ``bench/results_manual_plants.json`` and prints the markdown table.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from agents.alignment import DEFAULT_SEED  # noqa: E402 (the held-out plants' seeds)
from agents.baselines import make_baseline  # noqa: E402
from agents.manual_report import (  # noqa: E402
    ManualRun,
    episode_profiles,
    evaluate_manual,
    format_manual_table,
    summarise,
)
from agents.per_plant import draw_plants  # noqa: E402
from agents.reporting import json_row  # noqa: E402
from crane_env import DEFAULT_PARAMS  # noqa: E402

BLIND = ("direct", "zv", "zvd", "lqr", "replan")
INFORMED = ("lqr", "replan")
ENV_ID, RANDOM_ID = "SlewCraneManual-v0", "SlewCraneManualRandom-v0"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plants", type=int, default=50)
    ap.add_argument("--seed", type=int, default=DEFAULT_SEED)
    ap.add_argument("--sensors", default="realistic", choices=("ideal", "realistic"))
    ap.add_argument("--model", type=Path, default=None, help="a trained policy (SB3 zip) to add as 'policy'")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_manual_plants.json")
    args = ap.parse_args(argv)
    if args.plants < 1:
        ap.error(f"--plants must be >= 1, got {args.plants}")
    t0, load = time.perf_counter(), os.getloadavg()
    plants = draw_plants(RANDOM_ID, args.plants, args.seed)
    # the operator profile the nominal manual env draws at each plant's reset seed (the same for every
    # controller; the plant itself is the drawn one, given to the env)
    profiles = episode_profiles(args.plants, args.seed)
    runs: dict[str, ManualRun] = {}
    policy = None
    if args.model is not None:
        from agents.policy import load_policy

        policy = load_policy(args.model)
    names = [*BLIND, *(f"{n}_informed" for n in INFORMED), *(["policy"] if policy is not None else [])]
    for name in names:
        run = runs[name] = ManualRun()
        for plant, profile in zip(plants, profiles, strict=True):
            if name == "policy":
                ctrl = policy
            else:
                base, informed = name.removesuffix("_informed"), name.endswith("_informed")
                design = plant.params if informed else DEFAULT_PARAMS
                ctrl = make_baseline(base, design, task="manual", sensors=args.sensors)
            one = evaluate_manual(ctrl, [profile], plant.seed, plant.params, ENV_ID, sensors=args.sensors)
            run.segments += [{**s, "plant": plant.index} for s in one.segments]
            run.yardsticks += one.yardsticks
        print(f"{name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    summary = {name: summarise(run) for name, run in runs.items()}
    meta = {
        "command": "python bench/bench_manual_plants.py " + " ".join(argv or sys.argv[1:]),
        "plants": args.plants,
        "seed": args.seed,
        "sensors": args.sensors,
        "wall_s": round(time.perf_counter() - t0, 1),
        "load_before": [round(x, 2) for x in load],
        "load_after": [round(x, 2) for x in os.getloadavg()],
    }
    doc = {"meta": meta, "summary": {k: json_row(v) for k, v in summary.items()}}
    doc["segments"] = {k: [json_row(s) for s in r.segments] for k, r in runs.items()}
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps(meta))
    print(format_manual_table(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
