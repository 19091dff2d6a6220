"""Why a residual policy walks away from its base (issue 20, item 6): the return PPO climbs is the
return under its own exploration noise, and at the time-optimal plan that return ranks slower plans
higher.

PPO's objective is the expected return of its *stochastic* policy, ``E_eps[R(mu + sigma eps)]``
(the Gaussian-smoothed return), while the product judges the *deterministic* policy ``R(mu)``. The
two have the same maximiser only where the return is smooth and symmetric around it. The LP plan
is not such a point: it holds the drive at its limit (noise there is clipped on one side) and reaches
the usable band on its edge, so the noise costs it more than it costs a slower plan with margins.
This benchmark rolls out the LP plan and slower plans (the smoothest plan of a longer duration; a
lower torque limit) through a residual policy's composition, ``a = clip(a_base + scale a_res)``,
with the residual drawn as PPO draws it (``a_res = clip(sigma eps, -1, 1)``, ``eps ~ N(0, 1)`` per
step) and prints, per plan and noise level, the mean undiscounted return of the aligned reward
(``-time_to_usable`` for a usable episode), the usable fraction and the median ``time_to_usable``.
Where a slower plan's noisy mean return is above the LP plan's, PPO's gradient points away from the
LP plan, whatever the reward's deterministic ranking.

    python bench/bench_smoothing.py                         # the start-up, 256 episodes per cell
    python bench/bench_smoothing.py --env SlewCraneStop-v1 --episodes 512
    python bench/bench_smoothing.py --sigmas 0 0.02 0.1 0.2 --durations 4.2 4.6 --json out.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def plans(durations: list[float], commands: list[float]) -> list[tuple[str, dict]]:
    """The plans compared: the LP plan (the time-optimal start), then slower ones."""
    out = [("LP plan", {})]
    out += [(f"smoothest {d:g} s", {"limits": {"duration": d}}) for d in durations]
    out += [(f"LP at {c:g} M_max", {"limits": {"command": c}}) for c in commands]
    return out


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    from agents.cli import finite_float, positive_float, positive_int, seed
    from agents.evaluation import env_ids

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="SlewCrane-v1", choices=env_ids(), help="env id (default SlewCrane-v1)")
    ap.add_argument("--episodes", type=positive_int, default=256, help="episodes per plan and noise level")
    ap.add_argument(
        "--sigmas",
        type=finite_float,
        nargs="+",
        default=[0.0, 0.02, 0.05, 0.1, 0.2],
        help="residual noise std (the policy's exp(log_std); 0.1 = the residual default, log_std -2.3)",
    )
    ap.add_argument(
        "--scale", type=positive_float, default=0.5, help="the residual's authority (default 0.5)"
    )
    ap.add_argument(
        "--durations",
        type=positive_float,
        nargs="*",
        default=[4.0, 4.2, 4.6, 5.0],
        help="slower plans' lengths [s]",
    )
    ap.add_argument(
        "--commands", type=positive_float, nargs="*", default=[0.9], help="lower torque limits (x M_max)"
    )
    ap.add_argument("--seed", type=seed, default=0)
    ap.add_argument("--json", type=Path, help="write the table here too")
    return ap


def run(args: argparse.Namespace) -> int:
    """The table of ``args`` (a bad env id or noise level: ``ValueError``)."""
    from agents.residual import explored_returns

    t0 = time.perf_counter()
    rows = []
    for name, kw in plans(args.durations, args.commands):
        for s in args.sigmas:
            res = explored_returns(args.env, "tracking", kw, s, args.episodes, args.scale, args.seed)
            rows.append({"plan": name, "sigma": s, "noise_M_max": s * args.scale, **res})
            print(
                f"{name:22s} sigma {s:5.3f} (noise {100 * s * args.scale:4.1f} % M_max): return "
                f"{res['mean_return']:9.3f}  usable {res['usable']:5.3f}  median ttu {res['median_ttu']:.3f}",
                flush=True,
            )
    print(f"{args.env}: {time.perf_counter() - t0:.0f} s")
    print("\nRank of each plan by mean return, per noise level (1 = top):")
    for s in args.sigmas:
        cell = sorted((r for r in rows if r["sigma"] == s), key=lambda r: -r["mean_return"])
        print(f"  sigma {s:5.3f}: " + " > ".join(f"{r['plan']} ({r['mean_return']:.2f})" for r in cell))
    if args.json:
        args.json.write_text(json.dumps({"env": args.env, "episodes": args.episodes, "rows": rows}, indent=1))
    return 0


def main(argv: list[str] | None = None) -> int:
    """The CLI: errors as one line and exit 2 (:func:`agents.cli.run_main`)."""
    from agents.cli import run_main

    args = build_parser().parse_args(argv)
    if any(s < 0 for s in args.sigmas):
        build_parser().error("--sigmas must be >= 0")
    return run_main("bench_smoothing.py", lambda: run(args))


if __name__ == "__main__":
    sys.exit(main())
