"""Training benchmark: the default PPO run per seed, judged against the direct start and the LP limit.

    python bench/bench_train.py --seeds 0 1 2            # train what is missing, then summarise
    python bench/bench_train.py --seeds 0 1 2 --no-train # summarise existing run folders only

For each seed it runs (unless the run folder already has ``summary.yml``) the default command,
``python train.py --algo ppo --seed S``, then reads the run's ``summary.yml`` (wall time,
steps/s) and ``metrics.json`` (the best model against every baseline, SPEC §4 yardsticks over
40 s) and prints, per seed: time_to_usable against the LP limit (SPEC §4) and whether the policy
beats the direct start on every yardstick (lower is better for each; t95 and time_to_usable
count as beaten when the direct start never reaches them). Writes ``bench/results_train.json``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from crane_env.metrics import beats  # noqa: E402


def summarise(run: Path, lp_limit: float) -> dict:
    summary = yaml.safe_load((run / "summary.yml").read_text())
    metrics = json.loads((run / "metrics.json").read_text())
    pol, direct = metrics["policy"], metrics["direct"]
    ttu = pol["time_to_usable"]
    b = beats(pol, direct)
    return {
        "run": str(run),
        "wall_time_s": summary["wall_time_s"],
        "steps": summary["timesteps"],
        "steps_per_s": summary["steps_per_s"],
        "policy": pol,
        "direct": direct,
        "optimal": metrics.get("optimal"),
        "lp_limit_s": lp_limit,
        "time_to_usable_over_lp": None if ttu is None else ttu / lp_limit,
        "beats_direct": b,
        "beats_direct_on_every_yardstick": all(b.values()),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--no-train", action="store_true", help="only summarise existing run folders")
    ap.add_argument("--runs", type=Path, default=ROOT / "runs")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results_train.json")
    args = ap.parse_args(argv)

    from agents.baselines import lp_limit
    from crane_env import CraneParams

    limit, _ = lp_limit(CraneParams())
    rows = []
    for seed in args.seeds:
        run = args.runs / f"ppo_SlewCrane-v0_{seed}"
        if not (run / "summary.yml").exists():
            if args.no_train:
                print(f"seed {seed}: no finished run in {run}", file=sys.stderr)
                continue
            subprocess.run([sys.executable, str(ROOT / "train.py"), "--algo", "ppo", "--seed", str(seed),
                            "--out", str(run), "--no-progress-bar"], check=True, cwd=ROOT)
        rows.append({"seed": seed, **summarise(run, limit)})

    print(f"LP limit (SPEC §4): {limit:.2f} s")
    print("| seed | wall [s] | steps/s | time_to_usable [s] | / LP limit | t95 [s] | dynamic factor | peak M [kN m] "
          "| residual d_p [m] | beats direct on every yardstick |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        p = r["policy"]
        ttu = "-" if p["time_to_usable"] is None else f"{p['time_to_usable']:.2f}"
        ratio = "-" if r["time_to_usable_over_lp"] is None else f"{r['time_to_usable_over_lp']:.2f}"
        lost = [k for k, ok in r["beats_direct"].items() if not ok]
        print(f"| {r['seed']} | {r['wall_time_s']:.0f} | {r['steps_per_s']:.0f} | {ttu} | {ratio} | {p['t95']:.2f} | "
              f"{p['dynamic_factor']:.2f} | {p['peak_drive_torque'] / 1e3:.0f} | {p['residual_d_p']:.3f} | "
              f"{'yes' if not lost else 'no: ' + ', '.join(lost)} |")
    args.out.write_text(json.dumps({"lp_limit_s": limit, "runs": rows}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
