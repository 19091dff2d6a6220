"""Robust agents (issue "Robust anti-sway"): per training seed, the per-plant yardstick on held-out plants,
over seeds the IQM.

    python bench/bench_robust.py --envs SlewCraneRandom-v0 SlewCraneInformed-v0 --seeds 0 1 2
    python bench/bench_robust.py --envs SlewCraneInformed-v0 --seeds 0 1 2 --no-train   # existing runs only
    python bench/bench_robust.py --envs SlewCraneStopRandom-v0 --seeds 0 --plants 30        # a quicker look

For each env and seed it trains (unless ``runs/robust_<env>_<seed>`` already has ``best_model.zip``)
``python train.py --algo ppo --env ENV --seed K --out runs/robust_<env>_<K>`` (timed through
``bench/bench_train.py``'s :func:`train_run`; ``--train-args`` adds flags), then judges every run's
``best_model.zip`` (spec §9, :mod:`agents.per_plant`):

* on ``--plants`` (100) held-out plants drawn with ``--plant-seed`` (1000000 on: seeds training
  never uses; its envs are seeded from the run's seed, its best-model evaluations draw their
  plants at ``10000 + 100 seed + k``, :func:`agents.rl.eval_plants`) under ``--sensors`` (realistic): per seed
  the policy's ``ratio_median``, ``ratio_p90``, ``ratio_iqm``, ``usable_fraction`` (of ``time_to_usable`` over
  each plant's own LP limit) against every baseline of the env's task (designed from nominal for a blind env,
  from the measured plant for an informed one; evaluated once, on the same plants, with the same sensors and
  noise);
* on the nominal plant with ideal sensors (the move at 90 degrees): the ratio to its LP limit;
* the issue's bars per seed (:data:`BARS`); over the seeds, the interquartile mean of each figure
  with its bootstrap 95 % confidence interval (:func:`agents.reporting.bootstrap_ci`);
* the training wall time and steps/s of each run (its ``summary.yml``, :func:`run_timing`).

Writes ``bench/results_robust.json`` (``null``: infinite, a policy never usable on enough plants;
listed under ``"infinite"``) and each env's per-plant report (``metrics.md``, ``plants.csv``,
``ratios.png``) to ``runs/robust_<env>_report/``; prints one table per env.
"""

from __future__ import annotations

import argparse
import json
import math
import shlex
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_train import ensure_run, run_timing  # noqa: E402  (bench/ is the script's folder, on sys.path)

#: The issue's bars (realistic sensors, held-out plants, per training seed): informed and blind.
BARS = {
    "informed": {
        "usable_fraction": 1.0,
        "ratio_median": 1.2,
        "ratio_p90": 1.5,
        "beats_on": ("ratio_median", "ratio_p90"),
    },
    "blind": {"usable_fraction": 0.99, "ratio_median": 1.6, "ratio_p90": None, "beats_on": ("ratio_median",)},
}
#: On the nominal plant with ideal sensors: at most this ratio to the LP limit.
NOMINAL_BAR = 1.5
#: The first held-out plant's reset seed: above every seed training uses (its envs' seeds are the
#: run's, its best-model evaluations' plants ``10000 + 100 seed + k``, agents.rl.eval_plants).
HELD_OUT_SEED = 1_000_000
#: The figures summarised over seeds.
FIGURES = ("ratio_median", "ratio_p90", "ratio_iqm", "usable_fraction", "nominal_ratio")


def nominal_options(task) -> dict:
    """Reset options that pin a random env's plant to the nominal one (the move: at 90 degrees)."""
    from agents.per_plant import PLANT_FIELDS
    from crane_env import DEFAULT_PARAMS

    opts = {k: getattr(DEFAULT_PARAMS, k) for k in PLANT_FIELDS}
    return {**opts, "target_angle": 90.0} if task.target_position else opts


def judge(row: dict, baselines: dict, informed: bool) -> dict:
    """The bars of one seed's ``row`` (its summary plus ``nominal_ratio``) against ``baselines``'
    summaries."""
    bars = BARS["informed" if informed else "blind"]
    below = {name: {k: row[k] < b[k] for k in bars["beats_on"]} for name, b in baselines.items()}
    checks = {
        "usable": row["usable_fraction"] >= bars["usable_fraction"],
        "ratio_median": row["ratio_median"] <= bars["ratio_median"],
        "below_every_baseline": all(all(v.values()) for v in below.values()),
        "nominal": row["nominal_ratio"] <= NOMINAL_BAR,
    }
    if bars["ratio_p90"] is not None:
        checks["ratio_p90"] = row["ratio_p90"] <= bars["ratio_p90"]
    return {"below": below, "checks": checks, "meets_bars": all(checks.values())}


def bench_env(env_id: str, runs: dict[int, Path], args) -> dict:
    """Every run of ``env_id`` (``{seed: run folder}``) and the task's baselines on the same plants."""
    import gymnasium as gym

    from agents.evaluation import env_task
    from agents.per_plant import check_policy, draw_plants, evaluate_plants, summarise, write_report
    from agents.policy import load_policy
    from agents.reporting import bootstrap_ci

    task = env_task(env_id)
    informed = bool(gym.spec(env_id).kwargs.get("informed", False))
    policies = {}
    for k, run in runs.items():
        policies[f"seed {k}"] = load_policy(run / "best_model.zip")
        check_policy(policies[f"seed {k}"], env_id, str(run / "best_model.zip"))
    progress = lambda s: print(f"{env_id}: {s}", file=sys.stderr)  # noqa: E731
    t0 = time.perf_counter()
    plants = draw_plants(env_id, args.plants, args.plant_seed, sensors=args.sensors, progress=progress)
    t_plants = time.perf_counter() - t0
    held = evaluate_plants(env_id, plants, None, policies, sensors=args.sensors, progress=progress)
    held.seconds = {"plants": t_plants, **held.seconds}
    write_report(held, args.runs / f"robust_{env_id}_report")
    summary = summarise(held)
    nominal = draw_plants(env_id, 1, args.plant_seed, options=nominal_options(task))
    nom = evaluate_plants(env_id, nominal, [], policies, options=nominal_options(task))
    keep = ("ratio_median", "ratio_p90", "ratio_iqm", "usable_fraction", "n_usable", "design_failures")
    baselines = {
        n: {k: v for k, v in s.items() if k in keep} for n, s in summary.items() if n not in policies
    }
    seeds = []
    for k, run in runs.items():
        name = f"seed {k}"
        row = {f: summary[name][f] for f in keep[:-1]}
        row["nominal_ratio"] = float(nom.ratios(name)[0])
        seeds.append(
            {"seed": k, "run": str(run), **run_timing(run), **row, **judge(row, baselines, informed)}
        )
    over = {f: bootstrap_ci([s[f] for s in seeds]) for f in FIGURES} if seeds else {}
    return {
        "env_id": env_id,
        "informed": informed,
        "plants": args.plants,
        "plant_seed": args.plant_seed,
        "sensors": args.sensors,
        "nominal_lp_limit_s": nominal[0].limit,
        "evaluation_seconds": held.seconds,
        "baselines": baselines,
        "seeds": seeds,
        "over_seeds": over,
    }


def _fmt(v, spec=".2f") -> str:
    return "-" if v is None else "inf" if isinstance(v, float) and math.isinf(v) else format(v, spec)


def print_env(res: dict) -> None:
    print(
        f"\n## {res['env_id']}: {res['plants']} held-out plants (seed {res['plant_seed']}), sensors "
        f"{res['sensors']}\n"
    )
    print(
        "| row | ratio median | ratio p90 | ratio IQM | usable | nominal ratio | train wall [s] | steps/s "
        "| meets the bars |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---|")
    for s in res["seeds"]:
        failed = [k for k, ok in s["checks"].items() if not ok]
        print(
            f"| seed {s['seed']} | {_fmt(s['ratio_median'])} | {_fmt(s['ratio_p90'])} | "
            f"{_fmt(s['ratio_iqm'])} "
            f"| {s['usable_fraction']:.2f} | {_fmt(s['nominal_ratio'])} | {_fmt(s['wall_time_s'], '.0f')} "
            f"| {_fmt(s['steps_per_s'], '.0f')} "
            f"| {'yes' if s['meets_bars'] else 'no: ' + ', '.join(failed)} |"
        )
    for f, ci in res["over_seeds"].items():
        print(
            f"| IQM over seeds: {f} | {_fmt(ci['value'])} [{_fmt(ci['ci_low'])}, {_fmt(ci['ci_high'])}] "
            "| | | | | | | |"
        )
    for name, b in res["baselines"].items():
        print(
            f"| {name} | {_fmt(b['ratio_median'])} | {_fmt(b['ratio_p90'])} | {_fmt(b['ratio_iqm'])} "
            f"| {b['usable_fraction']:.2f} | | | | |"
        )


def main(argv: list[str] | None = None) -> int:
    from agents.cli import positive_int, run_main, seed
    from agents.per_plant import SENSORS, per_plant_env_ids

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--envs",
        nargs="+",
        default=["SlewCraneRandom-v0", "SlewCraneInformed-v0"],
        choices=per_plant_env_ids(),
    )
    ap.add_argument("--seeds", type=seed, nargs="+", default=[0, 1, 2], help="training seeds")
    ap.add_argument(
        "--no-train", action="store_true", help="only evaluate the run folders that have a best model"
    )
    ap.add_argument("--train-args", default="", help='extra flags for train.py, e.g. "-n 2000000"')
    ap.add_argument("--plants", type=positive_int, default=100, help="held-out plants (default 100)")
    ap.add_argument(
        "--plant-seed",
        type=seed,
        default=HELD_OUT_SEED,
        help=f"reset seed of the first held-out plant (default {HELD_OUT_SEED})",
    )
    ap.add_argument(
        "--sensors",
        default="realistic",
        choices=SENSORS,
        help="the held-out plants' sensors (default realistic)",
    )
    ap.add_argument("--runs", type=Path, default=ROOT / "runs")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_robust.json")
    args = ap.parse_args(argv)

    def body() -> int:
        from agents.reporting import json_row

        results = []
        for env_id in args.envs:
            runs = {}
            for k in args.seeds:
                run = args.runs / f"robust_{env_id}_{k}"
                if ensure_run(
                    "ppo", env_id, k, run, "best_model.zip", args.no_train, shlex.split(args.train_args)
                ):
                    runs[k] = run
            if not runs:
                continue
            res = bench_env(env_id, runs, args)
            print_env(res)
            results.append(res)
        if not results:
            raise ValueError(
                f"no run with a best model in {args.runs} to evaluate (drop --no-train to train them)"
            )
        args.out.write_text(json.dumps(json_row({"results": results}), indent=2) + "\n")
        print(f"\nwrote {args.out}")
        return 0

    return run_main(ap.prog, body)


if __name__ == "__main__":
    sys.exit(main())
