"""Training benchmark: the default PPO run per seed, judged against the direct start and the LP limit.

    python bench/bench_train.py --seeds 0 1 2            # train what is missing, then summarise
    python bench/bench_train.py --seeds 0 1 2 --no-train # summarise existing run folders only
    python bench/bench_train.py --algos a2c sac td3 --seeds 0
    python bench/bench_train.py --env SlewCraneStop-v0 --seeds 0 1 2   # another task (bars: bench_tasks.py)

For each algorithm and seed it runs (unless the run folder already has ``summary.yml``) the
default command, ``python train.py --algo A --seed S``, timing the whole command (training and
the final evaluation; kept in the run folder's ``bench_command.json``), then reads the run's ``summary.yml``
(wall time, steps/s) and ``metrics.json`` (the best model against every baseline, spec §4 yardsticks over
40 s) and prints, per seed: time_to_usable against the LP limit (spec §4) and whether the policy beats the
direct start on every yardstick (lower is better for each; t95 and time_to_usable count as beaten when the
direct start never reaches them). Writes ``bench/results_train.json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from crane_env.metrics import beats  # noqa: E402


def train_run(algo: str, env_id: str, seed: int, run: Path, extra: list[str] | tuple[str, ...] = ()) -> float:
    """``python train.py --algo A --seed S --env ENV --out RUN`` (and ``extra`` flags), timed as a
    whole (training and the final evaluation); the time is kept in the run's ``bench_command.json``."""
    t0 = time.perf_counter()
    subprocess.run(
        [
            sys.executable,
            str(ROOT / "train.py"),
            "--algo",
            algo,
            "--seed",
            str(seed),
            "--env",
            env_id,
            "--out",
            str(run),
            "--no-progress-bar",
            *extra,
        ],
        check=True,
        cwd=ROOT,
    )
    wall = time.perf_counter() - t0
    (run / "bench_command.json").write_text(json.dumps({"command_wall_s": wall}))
    return wall


def ensure_run(
    algo: str,
    env_id: str,
    seed: int,
    run: Path,
    done: str,
    no_train: bool,
    extra: list[str] | tuple[str, ...] = (),
) -> bool:
    """Whether ``run`` holds a finished run (its file ``done``), trained first with :func:`train_run`
    unless ``no_train`` (then a missing run is reported on stderr and ``False`` returned)."""
    if (run / done).exists():
        return True
    if no_train:
        print(f"{env_id} {algo} seed {seed}: no {done} in {run}", file=sys.stderr)
        return False
    train_run(algo, env_id, seed, run, extra)
    return True


def run_timing(run: Path) -> dict:
    """A finished run's ``wall_time_s``, ``steps``, ``steps_per_s`` (its ``summary.yml``) and the whole
    command's ``command_wall_s`` (``bench_command.json``); ``None`` for what the run folder does not hold."""
    path = run / "summary.yml"
    summary = yaml.safe_load(path.read_text()) if path.exists() else {}
    timing = run / "bench_command.json"
    return {
        "wall_time_s": summary.get("wall_time_s"),
        "steps": summary.get("timesteps"),
        "steps_per_s": summary.get("steps_per_s"),
        "command_wall_s": json.loads(timing.read_text())["command_wall_s"] if timing.exists() else None,
    }


def summarise(run: Path, lp_limit: float, task=None) -> dict:
    metrics = json.loads((run / "metrics.json").read_text())
    pol, direct = metrics["policy"], metrics["direct"]
    ttu = pol["time_to_usable"]
    b = beats(pol, direct, task)
    return {
        "run": str(run),
        **run_timing(run),
        "policy": pol,
        "direct": direct,
        "optimal": metrics.get("optimal"),
        "lp_limit_s": lp_limit,
        "time_to_usable_over_lp": None if ttu is None else ttu / lp_limit,
        "beats_direct": b,
        "beats_direct_on_every_yardstick": all(b.values()),
    }


def _fmt(value: float | None, spec: str = ".2f") -> str:
    return "-" if value is None else format(value, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algos", nargs="+", default=["ppo"])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--env", default="SlewCrane-v0", help="env id (default SlewCrane-v0)")
    ap.add_argument("--no-train", action="store_true", help="only summarise existing run folders")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs")
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="results file (default bench/results_train.json; "
        "bench/results_train_<env>.json for another env)",
    )
    args = ap.parse_args(argv)

    import math

    from agents.baselines import lp_limit
    from agents.evaluation import env_task
    from crane_env import CraneParams

    task = env_task(args.env)
    if args.out is None:
        name = "results_train.json" if args.env == "SlewCrane-v0" else f"results_train_{args.env}.json"
        args.out = ROOT / "bench" / name
    # (train.py's final evaluation: the move at 90 degrees)
    theta = math.radians(90.0) if task.target_position else 0.0
    limit, _ = lp_limit(CraneParams(), task=task, theta=theta)
    rows = []
    for algo in args.algos:
        for seed in args.seeds:
            run = args.runs / f"{algo}_{args.env}_{seed}"
            if not ensure_run(algo, args.env, seed, run, "summary.yml", args.no_train):
                continue
            rows.append({"algo": algo, "seed": seed, **summarise(run, limit, task)})

    if not rows:  # (not an empty table over the results of another day)
        print(
            f"bench_train.py: no finished run of {args.env} in {args.runs} (drop --no-train to train); "
            f"{args.out} left as it is",
            file=sys.stderr,
        )
        return 2
    print(f"{args.env}: LP limit (spec §4, §8): {limit:.2f} s")
    print(
        "| algo | seed | command wall [s] | training wall [s] | steps/s | time_to_usable [s] | / LP limit "
        "| t95 [s] | dynamic factor | peak M [kN m] | residual d_p [m] | beats direct on every yardstick |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        p = r["policy"]
        lost = [k for k, ok in r["beats_direct"].items() if not ok]
        print(
            f"| {r['algo']} | {r['seed']} | {_fmt(r['command_wall_s'], '.0f')} | {r['wall_time_s']:.0f} "
            f"| {r['steps_per_s']:.0f} | {_fmt(p['time_to_usable'])} | {_fmt(r['time_to_usable_over_lp'])} "
            f"| {_fmt(p.get('t95'))} | {p['dynamic_factor']:.2f} | {p['peak_drive_torque'] / 1e3:.0f} "
            f"| {p['residual_d_p']:.3f} | {'yes' if not lost else 'no: ' + ', '.join(lost)} |"
        )
    args.out.write_text(json.dumps({"env": args.env, "lp_limit_s": limit, "runs": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
