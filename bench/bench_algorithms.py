"""The benchmark across algorithms, as the RL Zoo publishes one: per algorithm, env and seed one
training from scratch at a fixed budget of env steps, scored by ``time_to_usable / LP limit``
(:mod:`agents.benchmark`), fanned out on a Ray cluster or a local process pool.

    python bench/bench_algorithms.py                          # the default plan, 3 seeds, 1 process
    python bench/bench_algorithms.py --workers 2 --resume     # 2 processes; keep the runs already done
    ray start --head --num-cpus 8                             # (a cluster; or join one)
    python bench/bench_algorithms.py --ray auto               # each training one Ray task (1 CPU)
    python bench/bench_algorithms.py --algos ppo sac --envs SlewCrane-v1 --budget sac=100000
    python bench/bench_algorithms.py --list                   # print the run list only

The default plan: every trainable algorithm on the start-up (``SlewCrane-v1``); PPO and SAC on the
stop (``SlewCraneStop-v1``) and the 90-degree move (``SlewCraneMove-v1:target_angle=90``);
RecurrentPPO on the blind start-up with realistic sensors (``SlewCraneRandom-v1:sensors=realistic``)
next to the classical ``adaptive`` baseline. ``--algos`` / ``--envs`` replace it by their product.
Budgets (env steps): ppo, a2c, trpo, recurrentppo 1e6; sac, td3, tqc 2e5 (``--budget ALGO=STEPS``).

Writes ``bench/results_algorithms.json`` after every run (``--resume`` skips the runs it has),
``docs/benchmark.md`` (the table) and ``docs/benchmark.png`` (the learning curves); the run folders
go to ``runs/bench_algorithms/``.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    from agents.benchmark import DEFAULT_EVALS
    from agents.cli import horizon, positive_int, seed

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algos", nargs="+", help="algorithms (with --envs: their product; default: the plan)")
    ap.add_argument("--envs", nargs="+", help="env specs ID[:key=value,...] (default: the plan's)")
    ap.add_argument("--seeds", type=seed, nargs="+", default=[0, 1, 2], help="training seeds (default 0 1 2)")
    ap.add_argument("--budget", action="append", default=[], metavar="ALGO=STEPS", help="env steps of ALGO")
    ap.add_argument(
        "--evals", type=positive_int, default=DEFAULT_EVALS, help="evaluations per training (the curve)"
    )
    ap.add_argument(
        "--eval-horizon", type=horizon, help="evaluation episodes [s] (default: the task's; a quick look)"
    )
    ap.add_argument("--baselines", nargs="*", help="classical baselines on every env (default: the plan's)")
    ap.add_argument("--ray", metavar="ADDRESS", help="run on the Ray cluster at ADDRESS (e.g. auto)")
    ap.add_argument("--workers", type=positive_int, default=1, help="local processes without --ray")
    ap.add_argument("--resume", action="store_true", help="keep the results file's runs, train the rest")
    ap.add_argument("--list", action="store_true", help="print the run list and exit")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs" / "bench_algorithms", help="run folders")
    ap.add_argument("--results", type=Path, default=ROOT / "bench" / "results_algorithms.json")
    ap.add_argument("--report", type=Path, default=ROOT / "docs" / "benchmark.md")
    ap.add_argument("--figure", type=Path, default=ROOT / "docs" / "benchmark.png")
    return ap


def run(args: argparse.Namespace, argv: list[str]) -> int:
    """The benchmark of ``args``; 0 when every run trained, 1 when some failed."""
    from agents import benchmark as bm
    from agents.benchmark_report import write_report
    from agents.cli import writable_dir
    from agents.rl.algos import TRAINABLE

    budgets = dict(bm.parse_budget(b) for b in args.budget)
    if args.algos or args.envs:
        pairs = [(a, e) for e in args.envs or [bm.START] for a in args.algos or TRAINABLE]
        baselines = {e: tuple(args.baselines or ()) for e in args.envs or [bm.START]}
    else:
        pairs = bm.default_pairs(TRAINABLE)
        baselines = bm.DEFAULT_BASELINES if args.baselines is None else {e: args.baselines for _, e in pairs}
    runs = bm.plan(pairs, args.seeds, budgets)
    if args.list:
        for r in runs:
            print(f"{r.algo:13s} {r.env:40s} seed {r.seed:<4d} {r.budget:>9d} env steps")
        return 0
    if args.ray:
        try:
            import ray  # noqa: F401
        except ImportError:
            raise ValueError("--ray needs the ray package (it is in requirements.lock)") from None
    writable_dir(args.runs, "--runs")
    results = bm.load_results(args.results) if args.resume else {"runs": {}, "baselines": {}}
    todo = [r for r in runs if r.key not in results["runs"]]
    print(f"{len(runs)} runs, {len(runs) - len(todo)} done before; training {len(todo)}", flush=True)
    for env, names in baselines.items():
        for name in names:
            key = f"{name}|{bm.EnvSpec.parse(env).label}"
            if key not in results["baselines"]:
                results["baselines"][key] = bm.baseline_row(name, env, args.eval_horizon)
    bm.save_results(args.results, results)

    def keep(row: dict) -> None:
        results["runs"][row["key"]] = row
        bm.save_results(args.results, results)
        print(f"done: {row['key']}: ratio {row['ratio']:.3g}, {row['wall_time_s']:.0f} s", flush=True)

    failed = bm.execute(
        todo,
        args.runs,
        keep,
        n_evals=args.evals,
        eval_horizon=args.eval_horizon,
        ray_address=args.ray,
        workers=args.workers,
    )
    command = " ".join(["python bench/bench_algorithms.py", *map(shlex.quote, argv)])
    print(write_report(results, args.report, args.figure, command))
    if failed:
        print(f"{len(failed)} runs failed: {', '.join(failed)}", file=sys.stderr)
    return 1 if failed else 0


def main(argv: list[str] | None = None) -> int:
    """The CLI: errors as one line and exit 2 (:func:`agents.cli.run_main`)."""
    from agents.cli import run_main

    argv = sys.argv[1:] if argv is None else argv
    args = build_parser().parse_args(argv)
    return run_main("bench_algorithms.py", lambda: run(args, argv))


if __name__ == "__main__":
    sys.exit(main())
