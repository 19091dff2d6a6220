"""The ``adaptive`` baseline's identification times, chosen on tuning plants (not a test).

:class:`agents.baselines.AdaptiveTracking` fits the plant at the times ``identify_at`` and re-plans
from each fit. This sweeps the candidate schedules of :data:`SCHEDULES` on ``--plants`` plants of
a random or informed env (reset seeds ``--seed`` on: by default 2000000, the tuning plants of the
``robust`` band, disjoint from the per-plant benchmark's held-out 1000000-1000099), realistic
sensors, every controller designed as the per-plant report designs it
(:func:`agents.per_plant.design_params`: nominal when blind, the measured plant when informed, its fit
then within the measurement's errors).

Per schedule: the median, 90th percentile and maximum of ``time_to_usable / limit`` (a plant
where it is never usable counts as infinitely slow), the usable fraction, and the wall time per
plant. Prints a markdown table and writes ``bench/results_adaptive.json`` (merged per env). Usage::

    python bench/bench_adaptive.py [--env SlewCraneRandom-v0] [--plants 40] [--seed 2000000] \\
        [--schedules 0 1 2]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from agents.baselines import AdaptiveTracking, design_kwargs
from agents.evaluation import env_task, evaluate_controller
from agents.per_plant import design_params, draw_plants, sensor_kwargs
from agents.reporting import json_row, ratio_summary

#: The identification schedules swept [s].
SCHEDULES: tuple[tuple[float, ...], ...] = (
    (1.0, 1.5, 2.0),
    (1.0, 1.5, 2.0, 2.5),
    (1.0, 1.5, 2.0, 2.5, 3.0),
    (0.75, 1.25, 1.75, 2.25),
    (1.0, 1.25, 1.5, 1.75, 2.0),
    (1.0, 2.0, 3.0),
    (0.5, 1.0, 1.5, 2.0, 2.5),
    (0.75, 1.25, 1.75, 2.25, 2.75),
    (1.0, 1.75, 2.5),
    (1.0, 1.5, 2.0, 2.5, 3.0, 3.5),
    (1.0,),
    (0.5, 1.0),
    (1.0, 1.5),
    (0.5, 1.0, 1.5),
)
OUT = Path(__file__).with_name("results_adaptive.json")


def sweep(env_id: str, n: int, seed: int, schedules, sensors: str = "realistic") -> list[dict]:
    """One row per schedule: the ratio summary over the plants and the wall time per plant."""
    task = env_task(env_id)
    plants = draw_plants(env_id, n, seed, sensors=sensors)
    rows = []
    for times in schedules:
        t0 = time.perf_counter()
        ttu = []
        for plant in plants:
            ctrl = AdaptiveTracking(
                design_params(plant),
                identify_at=times,
                target_speed=plant.target_speed,
                task=task,
                sensors=sensors,
                **design_kwargs("adaptive", plant.measured is not None),
            )
            _, m = evaluate_controller(
                ctrl, None, plant.horizon, env_id=env_id, seed=plant.seed, **sensor_kwargs(sensors)
            )
            ttu.append(m["time_to_usable"])
        ratios = np.array([np.inf if t is None else t for t in ttu]) / np.array([p.limit for p in plants])
        rows.append(
            {
                "identify_at": list(times),
                **ratio_summary(ratios),
                "max": float(ratios.max()),
                "seconds_per_plant": (time.perf_counter() - t0) / n,
            }
        )
        print(
            f"{times}: median {rows[-1]['ratio_median']:.3f}, p90 {rows[-1]['ratio_p90']:.3f}",
            file=sys.stderr,
            flush=True,
        )
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="SlewCraneRandom-v0")
    ap.add_argument("--plants", type=int, default=40)
    ap.add_argument("--seed", type=int, default=2000000)
    ap.add_argument(
        "--schedules", type=int, nargs="*", default=None, help="indices into SCHEDULES (default: all)"
    )
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    chosen = SCHEDULES if args.schedules is None else [SCHEDULES[i] for i in args.schedules]
    rows = sweep(args.env, args.plants, args.seed, chosen)
    print(f"\n## adaptive on {args.plants} plants of {args.env} (seeds {args.seed} on), realistic sensors")
    print("| identify_at [s] | median | p90 | max | usable | s/plant |\n|---|---:|---:|---:|---:|---:|")
    for r in rows:
        print(
            f"| {', '.join(f'{t:g}' for t in r['identify_at'])} | {r['ratio_median']:.3f} | "
            f"{r['ratio_p90']:.3f} | "
            f"{r['max']:.3f} | {r['usable_fraction']:.2f} | {r['seconds_per_plant']:.2f} |"
        )
    data = json.loads(args.out.read_text()) if args.out.exists() else {}
    data[args.env] = {
        "plants": args.plants,
        "seed": args.seed,
        "sensors": "realistic",
        "rows": [json_row(r) for r in rows],
    }
    args.out.write_text(json.dumps(data, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
