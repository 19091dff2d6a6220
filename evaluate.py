"""Evaluate controllers on the slewing crane; ``--paper`` reproduces the reference paper's direct start.

Thin CLI over :mod:`agents.evaluation`; see ``python evaluate.py --help`` and docs/evaluate.md.

Examples::

    python evaluate.py                                  # every baseline (+ the shipped policy) at the defaults
    python evaluate.py --controllers lqr,optimal --param m=3000
    python evaluate.py --model runs/ppo_SlewCrane-v0_0/best_model.zip --sweep --out out/sweep
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

DEFAULT_MODEL = Path(__file__).resolve().parent / "models" / "ppo_SlewCrane-v0.zip"
CONTROLLERS = ("direct", "ramp", "zv", "zvd", "ei", "lqr", "optimal")


def build_parser() -> argparse.ArgumentParser:
    from agents.cli import positive_float, positive_int, seed

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--paper", action="store_true", help="reproduce the paper's direct-on-line start (figures + paper_peaks.csv)")
    ap.add_argument("--out", type=Path, default=Path("out"), help="output directory (default: out)")
    ap.add_argument("--controllers", default=",".join(CONTROLLERS), help=f"comma-separated baselines (default: all: {','.join(CONTROLLERS)})")
    ap.add_argument("--model", type=Path, default=None, help="an SB3 zip from train.py, evaluated as 'policy' (default: models/ppo_SlewCrane-v0.zip if present); "
                    "its X_vecnormalize.pkl must be beside it unless its run's config.yml says normalize off")
    ap.add_argument("--raw-obs", action="store_true", help="evaluate --model on raw observations when it has no VecNormalize statistics "
                    "(only for a model trained without normalisation)")
    ap.add_argument("--no-model", action="store_true", help="do not evaluate the default shipped policy")
    ap.add_argument("--env", default="SlewCrane-v0", choices=["SlewCrane-v0", "SlewCraneRandom-v0"], help="SlewCrane-v0 (deterministic) or SlewCraneRandom-v0 (plant drawn per episode)")
    ap.add_argument("--episodes", type=positive_int, default=1, help="episodes per controller; >1 only differs on SlewCraneRandom-v0 (averaged)")
    ap.add_argument("--seed", type=seed, default=0, help="seed of the first episode (random env)")
    ap.add_argument("--horizon", type=positive_float, default=40.0, help="rollout length [s] (default 40)")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="plant parameter override (repeatable), e.g. --param m=3000")
    ap.add_argument("--redesign", action="store_true", help="design the baselines for the overridden plant (default: for the nominal one)")
    ap.add_argument("--sweep", action="store_true", help="also run the robustness grid over m, l, l1, rho (controllers designed for nominal)")
    ap.add_argument("--sweep-factors", default=None, help="comma-separated factors on the nominal values (default 0.6,0.8,0.9,1.1,1.2,1.4)")
    ap.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    return ap


def parse_params(items: list[str]) -> dict[str, float]:
    """``["m=3000", "l=6"]`` -> ``{"m": 3000.0, "l": 6.0}`` (ValueError naming a bad item)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ValueError(f"--param expects NAME=VALUE, got {item!r}")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ValueError(f"--param {name.strip()}: not a number: {value!r}") from None
    return out


def parse_factors(text: str) -> list[float]:
    """``"0.8,1.2"`` -> ``[0.8, 1.2]``: positive finite factors (ValueError naming a bad one)."""
    from agents.cli import positive_float

    try:
        factors = [positive_float(f) for f in text.split(",") if f.strip()]
    except argparse.ArgumentTypeError as exc:
        raise ValueError(f"--sweep-factors: {exc}") from None
    if not factors:
        raise ValueError(f"--sweep-factors: no factor in {text!r}")
    return factors


def main(argv: list[str] | None = None) -> int:
    from agents.cli import run_main, writable_dir

    args = build_parser().parse_args(argv)

    def body() -> int:
        writable_dir(args.out, "--out")  # before the work, not after it
        if args.paper:
            from crane_env.paper import reproduce_paper

            reproduce_paper(args.out)
            return 0
        return _evaluate(args)

    return run_main("evaluate.py", body)


def _evaluate(args) -> int:
    from agents.baselines import BASELINES, lp_plan, make_baselines
    from agents.evaluation import SWEEP_FACTORS, format_table, run_evaluation, sweep, sweep_summary
    from crane_env import DEFAULT_PARAMS

    t0 = time.perf_counter()
    names = [n.strip() for n in args.controllers.split(",") if n.strip()]
    if not names:
        raise ValueError(f"--controllers {args.controllers!r} names no controller; choose from {', '.join(BASELINES)}")
    factors = SWEEP_FACTORS if args.sweep_factors is None else parse_factors(args.sweep_factors)
    unknown = [n for n in names if n not in BASELINES]
    if unknown:
        raise ValueError(f"--controllers: unknown {', '.join(unknown)}; choose from {', '.join(BASELINES)}")
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    plant = DEFAULT_PARAMS.replace(**parse_params(args.param))
    design = plant if args.redesign else DEFAULT_PARAMS
    controllers = make_baselines(design, names, target_speed=plant.omega_star)
    model = args.model if args.model is not None else (None if args.no_model or not DEFAULT_MODEL.is_file() else DEFAULT_MODEL)
    if model is not None:
        from agents.policy import load_policy

        controllers["policy"] = load_policy(model, raw_obs=args.raw_obs)
    note = f"Plant: {'nominal' if plant == DEFAULT_PARAMS else ', '.join(args.param)}; baselines designed for the {'overridden' if args.redesign else 'nominal'} plant."
    if "SlewCraneRandom" not in args.env and args.episodes > 1:
        print(f"note: {args.env} is deterministic, the {args.episodes} episodes would be identical; running one")
    results = run_evaluation(
        controllers, plant, args.out, args.horizon, env_id=args.env, episodes=args.episodes, seed=args.seed,
        plots=not args.no_plots, note=note,
    )
    print(format_table(results))
    plan = lp_plan(design, plant.omega_star)
    print(f"\nLP limit (design plant): {plan.seconds:.2f} s ({plan.steps} periods of 50 ms)")
    if args.sweep:
        nominal = controllers
        if design != DEFAULT_PARAMS or plant.omega_star != DEFAULT_PARAMS.omega_star:  # the sweep is about nominal designs
            nominal = {**make_baselines(DEFAULT_PARAMS, names), **{k: v for k, v in controllers.items() if k == "policy"}}
        rows = sweep(nominal, args.out, DEFAULT_PARAMS, args.horizon, factors=factors, plots=not args.no_plots,
                     progress=lambda s: print(s, file=sys.stderr))
        print("\nSweep over m, l, l1, rho (controllers designed for the nominal plant):")
        print(format_table(sweep_summary(rows)))
    wrote = "metrics.json, metrics.md" + (", sweep.csv" if args.sweep else "") + ("" if args.no_plots else " and plots")
    print(f"\nwrote {wrote} to {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
