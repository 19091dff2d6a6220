"""The stop's and the move's bars (issue "Braking and the point-to-point slew"), per training seed.

    python bench/bench_tasks.py --seeds 0 1 2              # train what is missing, then judge every run
    python bench/bench_tasks.py --seeds 0 --no-train        # judge existing run folders only
    python bench/bench_tasks.py --envs SlewCraneMove-v0 --model agents/models/ppo_SlewCraneMove-v0.zip

For each env and seed it runs (unless the run folder already has ``summary.yml``) the default
command through ``bench/bench_train.py`` (``python train.py --algo ppo --env ENV --seed S``, timing
the whole command), then evaluates the run's ``best_model.zip`` on the nominal plant against the
task's direct baseline and LP limit (spec §8), with the evaluation horizon of the task:

* stop: ``time_to_usable`` over the stop's LP limit (bar 1.3x, aim 1.15x); beats the direct stop on
  the residual sway (``residual_d_g``, ``residual_d_p``, ``residual_nu1``, ``residual_nu``), the peak
  elastic torque, the peak drive torque and the torque-rate integral (energy is reported, not beaten);
* move, at 30, 90 and 180 degrees: ``time_to_usable`` over the move's LP limit at that angle (bars
  1.15x, 1.1x, 1.15x; aim 1.05x at 90), the peak speed over ``omega*`` (bar: at most 1.02), the
  residual sway (bar: under 5 cm);
* both: the direct baseline is not usable, the LP plan ends with zero residual.

Writes ``bench/results_tasks.json`` (the envs judged now; the others keep their rows) and prints one
markdown table per env.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench_train import ensure_run, run_timing  # noqa: E402  (bench/ is the script's folder, on sys.path)

#: The bars of the issue: (angle [deg] or None, time_to_usable / LP limit at most).
BARS = {"SlewCraneStop-v0": [(None, 1.3)], "SlewCraneMove-v0": [(30.0, 1.15), (90.0, 1.1), (180.0, 1.15)]}
#: The yardsticks the stop must beat the direct stop on.
STOP_BEATS = (
    "residual_d_g",
    "residual_d_p",
    "residual_nu1",
    "residual_nu",
    "peak_elastic_torque",
    "peak_drive_torque",
    "torque_rate_integral",
)
MAX_PEAK_SPEED = 1.02  # x omega*
MAX_RESIDUAL = 0.05  # m


def judge(env_id: str, model: Path) -> list[dict]:
    """The policy ``model`` against the direct baseline and the LP limit, one row per bar's angle."""
    from agents.baselines import lp_plan, make_baseline
    from agents.evaluation import env_task, evaluate_controller
    from agents.policy import load_policy
    from crane_env import DEFAULT_PARAMS as P
    from crane_env.metrics import beats

    task, policy = env_task(env_id), load_policy(model)
    rows = []
    for deg, bar in BARS[env_id]:
        theta = 0.0 if deg is None else math.radians(deg)
        options = None if deg is None else {"target_angle": deg}
        horizon = task.horizon(P, P.omega_star, theta)

        def run(c, horizon=horizon, options=options):  # (this angle's, bound: B023)
            return evaluate_controller(c, P, horizon, env_id=env_id, options=options)[1]

        pol = run(policy)
        direct = run(make_baseline("direct", P, task=task, theta=theta))
        optimal = run(make_baseline("optimal", P, task=task, theta=theta))
        limit = lp_plan(P, task=task, theta=theta).seconds
        ttu = pol["time_to_usable"]
        ratio = None if ttu is None else ttu / limit
        b = beats(pol, direct, task)
        residual = max(pol["residual_d_g"], pol["residual_d_p"])
        row = {
            "angle_deg": deg,
            "lp_limit_s": limit,
            "policy": pol,
            "direct": direct,
            "optimal": optimal,
            "time_to_usable_over_lp": ratio,
            "bar": bar,
            "within_bar": ratio is not None and ratio <= bar,
            "beats_direct": b,
            "direct_usable": direct["time_to_usable"] is not None,
            "optimal_residual": max(optimal["residual_d_g"], optimal["residual_d_p"]),
        }
        if task.target_position:
            row["peak_speed_over_omega"] = pol["peak_speed"] / P.omega_star
            row["meets_bars"] = (
                row["within_bar"]
                and row["peak_speed_over_omega"] <= MAX_PEAK_SPEED
                and residual < MAX_RESIDUAL
            )
        else:
            row["meets_bars"] = row["within_bar"] and all(b[k] for k in STOP_BEATS)
        rows.append(row)
    return rows


def _fmt(v, spec=".2f"):
    return "-" if v is None else format(v, spec)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", nargs="+", default=list(BARS), choices=list(BARS))
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--no-train", action="store_true", help="only judge existing run folders")
    ap.add_argument("--model", type=Path, default=None, help="judge this model instead of the runs (one env)")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_tasks.json")
    args = ap.parse_args(argv)

    results = {}
    for env_id in args.envs:
        if args.model is not None:
            results[env_id] = [{"model": str(args.model), "rows": judge(env_id, args.model)}]
            continue
        if not args.no_train:
            subprocess.run(
                [
                    sys.executable,
                    str(ROOT / "bench" / "bench_train.py"),
                    "--env",
                    env_id,
                    "--seeds",
                    *map(str, args.seeds),
                    "--runs",
                    str(args.runs),
                ],
                check=True,
                cwd=ROOT,
            )
        results[env_id] = []
        for seed in args.seeds:
            run = args.runs / f"ppo_{env_id}_{seed}"
            if not ensure_run("ppo", env_id, seed, run, "summary.yml", no_train=True):  # (trained above)
                continue
            results[env_id].append(
                {
                    "seed": seed,
                    "run": str(run),
                    **run_timing(run),
                    "rows": judge(env_id, run / "best_model.zip"),
                }
            )

    for env_id, runs in results.items():
        print(f"\n## {env_id}\n")
        print(
            "| seed | command wall [s] | steps/s | angle [deg] | time_to_usable [s] | LP limit [s] | / LP "
            "| bar | peak speed / omega* | residual [m] | loses to direct on | direct usable "
            "| meets the bars |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in runs:
            for row in r["rows"]:
                p = row["policy"]
                lost = [k for k, ok in row["beats_direct"].items() if not ok]
                print(
                    f"| {r.get('seed', '-')} | {_fmt(r.get('command_wall_s'), '.0f')} | "
                    f"{_fmt(r.get('steps_per_s'), '.0f')} "
                    f"| {_fmt(row['angle_deg'], '.0f')} | {_fmt(p['time_to_usable'])} | "
                    f"{row['lp_limit_s']:.2f} "
                    f"| {_fmt(row['time_to_usable_over_lp'])} | {row['bar']} | "
                    f"{_fmt(row.get('peak_speed_over_omega'), '.3f')} "
                    f"| {max(p['residual_d_g'], p['residual_d_p']):.3f} | {', '.join(lost) or '-'} "
                    f"| {'yes' if row['direct_usable'] else 'no'} | {'yes' if row['meets_bars'] else 'no'} |"
                )
    if not any(results.values()):
        print(f"bench_tasks.py: no finished run to judge; {args.out} left as it is", file=sys.stderr)
        return 2
    # (the envs not judged now keep their rows, and so does an env none of whose runs is finished)
    old = json.loads(args.out.read_text()) if args.out.exists() else {}
    args.out.write_text(json.dumps({**old, **{k: v for k, v in results.items() if v}}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
