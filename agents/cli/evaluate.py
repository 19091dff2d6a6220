"""Evaluate controllers on the slewing crane; ``--paper`` reproduces the reference paper's direct start
(``slewcrane-evaluate``, or ``python evaluate.py`` in a checkout).

Thin CLI over :mod:`agents.evaluation`; see ``python evaluate.py --help`` and docs/evaluate.md.

Examples::

    python evaluate.py                                  # every baseline (+ the shipped policy), defaults
    python evaluate.py --controllers lqr,optimal --param m=3000
    python evaluate.py --model runs/ppo_SlewCrane-v0_0/best_model.zip --sweep --out out/sweep
    python evaluate.py --env SlewCraneStop-v0           # braking (spec §8)
    python evaluate.py --env SlewCraneMove-v0 --target-angle 30 90 180   # the move, one report per angle
    python evaluate.py --env SlewCraneRandom-v0 --episodes 100 --seed 1000000 --sensors realistic
                                                        # per-plant report: 100 held-out plants (spec §9)
    python evaluate.py --env SlewCraneManual-v0 --episodes 20 --seed 0   # manual mode: 20 profiles (spec §10)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from agents.baselines import ALL_BASELINES, BASELINES, PER_PLANT_BASELINES, lp_plan, make_baselines, supports

#: The default baselines of a report on one plant (agents.baselines.registry: ``report="default"``).
CONTROLLERS = tuple(BASELINES)
#: ``--sensors`` choices (the env's ``sensors`` argument).
SENSORS = ("ideal", "realistic")
#: The move's target angle when ``--target-angle`` is not given [degrees].
DEFAULT_ANGLE = 90.0
#: The env when neither ``--env`` nor the model's card names one.
DEFAULT_ENV = "SlewCrane-v0"


def default_model(env_id: str) -> Path | None:
    """The shipped policy of an env, ``agents/models/ppo_<env id>.zip`` (package data), or ``None``."""
    from agents.policy import shipped_model

    return shipped_model(f"ppo_{env_id}")


def build_parser() -> argparse.ArgumentParser:
    from agents.cli import finite_float, horizon, positive_int, seed
    from agents.evaluation import env_ids

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--paper",
        action="store_true",
        help="reproduce the paper's direct-on-line start (figures + paper_peaks.csv)",
    )
    ap.add_argument("--out", type=Path, default=Path("out"), help="output directory (default: out)")
    ap.add_argument(
        "--controllers",
        default=None,
        help=f"comma-separated baselines (default: every one the task has: {','.join(CONTROLLERS)})",
    )
    ap.add_argument(
        "--model",
        type=Path,
        default=None,
        help="an SB3 zip from train.py, evaluated as 'policy' (default: the shipped "
        "agents/models/ppo_<env>.zip); its X_vecnormalize.pkl must be beside it unless its run's "
        "config.yml says normalize off",
    )
    ap.add_argument(
        "--raw-obs",
        action="store_true",
        help="evaluate --model on raw observations when it has no VecNormalize statistics "
        "(only for a model trained without normalisation)",
    )
    ap.add_argument("--no-model", action="store_true", help="do not evaluate the default shipped policy")
    ap.add_argument(
        "--env",
        default=None,
        choices=env_ids(),
        help="SlewCrane-v0 (start-up), SlewCraneStop-v0, SlewCraneMove-v0, "
        "or their ...Random-v0 / ...Informed-v0 versions (plant drawn per episode: the per-plant report), "
        "SlewCraneManual-v0 (manual mode: --episodes operator profiles, segments.csv); "
        f"default: the env on --model's card, else {DEFAULT_ENV}",
    )
    ap.add_argument(
        "--sensors",
        default="ideal",
        choices=SENSORS,
        help="the env's sensors (spec §9; default ideal: no noise, no delay)",
    )
    ap.add_argument(
        "--target-angle",
        type=finite_float,
        nargs="+",
        default=None,
        metavar="DEG",
        help=f"the move's target angle(s) [degrees] (default {DEFAULT_ANGLE:g}); "
        "several give one report each",
    )
    ap.add_argument(
        "--episodes",
        type=positive_int,
        default=1,
        help="a random or informed env: the number of held-out plants "
        "of the per-plant report (reset seeds --seed, --seed+1, ...); manual mode: the number of operator "
        "profiles (drawn at those reset seeds); another nominal env: one episode is run",
    )
    ap.add_argument(
        "--seed",
        type=seed,
        default=0,
        help="reset seed of the first episode / plant (also the sensor noise's)",
    )
    ap.add_argument(
        "--horizon",
        type=horizon,
        default=None,
        help="rollout length [s] (default: the task's, 40 s; the move's: its direct arrival + 20 s)",
    )
    ap.add_argument(
        "--param",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="plant parameter override (repeatable), e.g. --param m=3000",
    )
    ap.add_argument(
        "--redesign",
        action="store_true",
        help="design the baselines for the overridden plant (default: for the nominal one)",
    )
    ap.add_argument(
        "--sweep",
        action="store_true",
        help="also run the robustness grid over m, l, l1, rho (controllers designed for nominal)",
    )
    ap.add_argument(
        "--sweep-factors",
        default=None,
        help="comma-separated factors on the nominal values (default 0.6,0.8,0.9,1.1,1.2,1.4)",
    )
    ap.add_argument("--no-plots", action="store_true", help="skip the PNGs")
    ap.add_argument(
        "--video",
        action="store_true",
        help="also write video_<controller>.gif (and .mp4 with the 'video' extra), "
        "each next to the direct baseline",
    )
    ap.add_argument("--video-seconds", type=float, default=None, help="video length [s] (default 15)")
    ap.add_argument("--video-fps", type=float, default=None, help="video frames per second (default 10)")
    ap.add_argument(
        "--video-scale",
        type=float,
        default=None,
        help="video size relative to 600x420 px per panel (default 0.5)",
    )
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


def video_settings(args) -> dict[str, float]:
    """``seconds``, ``fps``, ``scale`` of ``--video`` (defaults filled in); ValueError for a value
    that is not positive or a ``--video-*`` flag without ``--video``."""
    given = {"seconds": args.video_seconds, "fps": args.video_fps, "scale": args.video_scale}
    if not args.video:
        unused = [f"--video-{k}" for k, v in given.items() if v is not None]
        if unused:
            raise ValueError(f"{', '.join(unused)} only applies with --video")
        return {}
    from agents.video import VIDEO_DEFAULTS, check_video_settings

    settings = {k: (VIDEO_DEFAULTS[k] if v is None else v) for k, v in given.items()}
    check_video_settings(settings, prefix="--video-")
    return settings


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


def check_flags(args) -> None:
    """Refuse flags that would be ignored without a word (ValueError naming them)."""
    if args.model is not None and args.no_model:
        raise ValueError("--model and --no-model contradict each other; give one")
    if args.raw_obs and args.model is None:
        raise ValueError("--raw-obs only applies with --model (the shipped policies have their statistics)")
    if args.sweep_factors is not None and not args.sweep and not args.paper:
        raise ValueError("--sweep-factors only applies with --sweep")


def model_and_env(args) -> Path | None:
    """The model to evaluate (``--model``, else the env's shipped one, else ``None``) and ``args.env``
    set: ``--env``, else the env on ``--model``'s card (said in one line), else :data:`DEFAULT_ENV`.

    Raises:
        ValueError: if ``--env`` is of another task than the one the model's card names.
    """
    from agents.evaluation import env_ids, env_task
    from agents.policy import trained_env

    card = trained_env(args.model) if args.model is not None else None
    if card is not None and card[0] not in env_ids():
        card = None  # (an env this project does not have: nothing to compare)
    if args.env is None:
        args.env = DEFAULT_ENV
        if card is not None and card[0] != DEFAULT_ENV:
            args.env = card[0]
            print(
                f"note: --model {args.model} was trained on {card[0]} (its card {card[1].name}); "
                "evaluating it there"
            )
    elif card is not None and env_task(card[0]).name != env_task(args.env).name:
        raise ValueError(
            f"--model {args.model} was trained on {card[0]} (its card {card[1].name}), the "
            f"{env_task(card[0]).name} task, not --env {args.env}'s {env_task(args.env).name} task; "
            f"drop --env to evaluate it on {card[0]}"
        )
    if args.model is not None:
        return args.model
    return None if args.no_model else default_model(args.env)


def load_checked_policy(args, model: Path):
    """``--model``'s policy, refused unless it observes what ``args.env`` gives (saying which env it
    was trained on, from its card)."""
    from agents.per_plant import check_policy
    from agents.policy import load_policy, trained_env

    policy = load_policy(model, raw_obs=args.raw_obs)
    try:
        check_policy(policy, args.env, name=f"--model {model}")
    except ValueError as exc:
        card = trained_env(model)
        where = f" (it was trained on {card[0]}, its card {card[1].name})" if card else ""
        raise ValueError(f"{exc}{where}") from None
    return policy


def angle_labels(angles: list[float]) -> list[str]:
    """Distinct labels of distinct target angles [degrees] (folder names, headings): ``{:g}``, with
    more digits where two would share one.

    Raises:
        ValueError: if an angle is given twice.
    """
    seen: set[float] = set()
    for a in angles:
        if a in seen:
            raise ValueError(f"--target-angle {a:g} is given twice; give each angle once")
        seen.add(a)
    for digits in range(6, 18):
        labels = [f"{a:.{digits}g}" for a in angles]
        if len(set(labels)) == len(angles):
            return labels
    return [repr(a) for a in angles]


def make_plant(items: list[str]):
    """The plant of ``--param`` overrides, refused (ValueError naming the parameter) when its model
    cannot be built (e.g. a value that overflows it)."""
    from crane_env import DEFAULT_PARAMS, SlewCraneEnv

    overrides = parse_params(items)
    if not overrides:
        return DEFAULT_PARAMS
    errors = (OverflowError, ZeroDivisionError, FloatingPointError, ValueError)
    try:
        plant = DEFAULT_PARAMS.replace(**overrides)
        SlewCraneEnv(params=plant).close()
    except errors as exc:
        culprits = []
        for name, value in overrides.items():  # (which override breaks the model on its own)
            try:
                SlewCraneEnv(params=DEFAULT_PARAMS.replace(**{name: value})).close()
            except errors:
                culprits.append(f"{name}={value:g}")
        named = ", ".join(culprits) or ", ".join(f"{k}={v:g}" for k, v in overrides.items())
        reason = " ".join(str(exc).split())
        raise ValueError(f"--param {named}: no usable plant model ({type(exc).__name__}: {reason})") from None
    return plant


def main(argv: list[str] | None = None) -> int:
    from agents.cli import run_main, writable_dir

    ap = build_parser()
    args = ap.parse_args(argv)

    def body() -> int:
        check_flags(args)
        writable_dir(args.out, "--out")  # before the work, not after it
        if args.paper:
            from crane_env.paper import reproduce_paper

            if args.sensors != "ideal":
                raise ValueError(
                    "--sensors does not apply to --paper (the paper's direct-on-line start has no sensors)"
                )
            reproduce_paper(args.out)
            return 0
        return _evaluate(args)

    return run_main(ap.prog, body)


def _evaluate(args) -> int:
    import math

    from agents.evaluation import SWEEP_FACTORS, env_task, format_table, run_evaluation, sweep, sweep_summary
    from agents.per_plant import is_per_plant, sensor_kwargs
    from crane_env import DEFAULT_PARAMS
    from crane_env.tasks.base import angle_value

    t0 = time.perf_counter()
    model = model_and_env(args)
    task = env_task(args.env)
    if task.name == "manual":
        return _manual(args, task, t0, model)
    if is_per_plant(args.env):
        return _per_plant(args, task, t0, model)
    names = parse_controllers(args.controllers, task, CONTROLLERS, ALL_BASELINES)
    env_kwargs = sensor_kwargs(args.sensors)
    factors = SWEEP_FACTORS if args.sweep_factors is None else parse_factors(args.sweep_factors)
    if args.target_angle is not None and not task.target_position:
        raise ValueError(f"--target-angle is for the move (SlewCraneMove-v0), not {args.env}")
    angles = [None]
    labels = [""]
    if task.target_position:
        angles = [
            math.degrees(angle_value("--target-angle", a)) for a in (args.target_angle or [DEFAULT_ANGLE])
        ]
        labels = angle_labels(angles)
    video = video_settings(args)
    plant = make_plant(args.param)
    design = plant if args.redesign else DEFAULT_PARAMS
    if model is None and not args.no_model:
        print(f"note: no shipped model agents/models/ppo_{args.env}.zip; evaluating the baselines only")
    policy = None
    if model is not None:
        policy = load_checked_policy(args, model)
    if args.episodes > 1:
        print(f"note: {args.env} has one plant, the {args.episodes} episodes would be alike; running one")
    for deg, label in zip(angles, labels, strict=True):
        theta = 0.0 if deg is None else math.radians(deg)
        out = args.out if len(angles) == 1 else args.out / f"theta_{label}deg"
        horizon = args.horizon if args.horizon is not None else task.horizon(plant, plant.omega_star, theta)
        controllers = make_baselines(
            design, names, target_speed=plant.omega_star, task=task, theta=theta, sensors=args.sensors
        )
        if policy is not None:
            controllers["policy"] = policy
        options = None if deg is None else {"target_angle": deg}
        note = (
            f"Plant: {'nominal' if plant == DEFAULT_PARAMS else ', '.join(args.param)}; "
            f"baselines designed for the {'overridden' if args.redesign else 'nominal'} plant."
            + ("" if deg is None else f" Target angle {label} degrees.")
            + f" Horizon {horizon:g} s."
            + ("" if args.sensors == "ideal" else f" Sensors: {args.sensors}.")
        )
        results = run_evaluation(
            controllers,
            plant,
            out,
            horizon,
            env_id=args.env,
            episodes=args.episodes,
            seed=args.seed,
            plots=not args.no_plots,
            note=note,
            options=options,
            **env_kwargs,
        )
        if deg is not None:
            print(f"\n## target angle {label} degrees")
        print(format_table(results))
        if args.video:
            from agents.video import video_rollouts, write_videos

            ref = (
                {}
                if "direct" in controllers
                else make_baselines(design, ["direct"], target_speed=plant.omega_star, task=task, theta=theta)
            )
            rollouts = video_rollouts(
                {**controllers, **ref},
                plant,
                horizon,
                env_id=args.env,
                options=options,
                seed=args.seed,
                **env_kwargs,
            )
            paths = write_videos(rollouts, plant, out, **video)
            print(f"wrote {', '.join(p.name for p in paths)} to {out}")
        plan = lp_plan(design, plant.omega_star, task=task, theta=theta)
        print(f"\nLP limit (design plant): {plan.seconds:.2f} s ({plan.steps} periods of 50 ms)")
        if args.sweep:
            nominal = controllers
            # the sweep is about nominal designs
            if design != DEFAULT_PARAMS or plant.omega_star != DEFAULT_PARAMS.omega_star:
                nominal = {
                    **make_baselines(DEFAULT_PARAMS, names, task=task, theta=theta, sensors=args.sensors),
                    **{k: v for k, v in controllers.items() if k == "policy"},
                }
            rows = sweep(
                nominal,
                out,
                DEFAULT_PARAMS,
                horizon,
                factors=factors,
                plots=not args.no_plots,
                progress=lambda s: print(s, file=sys.stderr),
                env_id=args.env.replace("Random", ""),
                options=options,
                seed=args.seed,
                **env_kwargs,
            )
            print("\nSweep over m, l, l1, rho (controllers designed for the nominal plant):")
            print(format_table(sweep_summary(rows)))
    wrote = (
        "metrics.json, metrics.md"
        + (", sweep.csv" if args.sweep else "")
        + ("" if args.no_plots else " and plots")
    )
    print(f"\nwrote {wrote} to {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


def parse_controllers(text: str | None, task, default, allowed) -> list[str]:
    """``--controllers``: the names in ``text`` (comma-separated; ``None``: those of ``default`` the
    task supports), each in ``allowed`` with a design for ``task`` (ValueError otherwise)."""
    if text is None:
        return [n for n in default if supports(n, task)]
    names = [n.strip() for n in text.split(",") if n.strip()]
    unknown = [n for n in names if n not in allowed]
    if unknown:
        raise ValueError(f"--controllers: unknown {', '.join(unknown)}; choose from {', '.join(allowed)}")
    if not names:
        raise ValueError(f"--controllers {text!r} names no controller; choose from {', '.join(allowed)}")
    unsupported = [n for n in names if not supports(n, task)]
    if unsupported:
        raise ValueError(f"--controllers: {', '.join(unsupported)} have no design for the {task.name} task")
    return names


def _manual(args, task, t0: float, model: Path | None) -> int:
    """Manual mode's report (spec §10, :mod:`agents.manual_report`): ``--episodes`` operator profiles."""
    from agents.manual_report import format_manual_table, run_manual_evaluation
    from agents.per_plant import is_per_plant, sensor_kwargs
    from crane_env import DEFAULT_PARAMS

    if is_per_plant(args.env):
        raise ValueError(f"{args.env}: manual mode has no per-plant report yet; use SlewCraneManual-v0")
    given = (("--sweep", args.sweep), ("--sweep-factors", args.sweep_factors), ("--horizon", args.horizon))
    given += (("--target-angle", args.target_angle),)
    unused = [flag for flag, value in given if value not in (None, False)]
    if unused:
        raise ValueError(
            f"{', '.join(unused)} not for manual mode ({args.env}: each episode lasts its profile)"
        )
    names = parse_controllers(args.controllers, task, CONTROLLERS, ALL_BASELINES)
    video, plant = video_settings(args), make_plant(args.param)
    design = plant if args.redesign else DEFAULT_PARAMS
    if model is None and not args.no_model:
        print(f"note: no shipped model agents/models/ppo_{args.env}.zip; evaluating the baselines only")
    kw = {"target_speed": plant.omega_star, "task": task, "sensors": args.sensors}
    controllers = make_baselines(design, names, **kw)
    if model is not None:
        controllers["policy"] = load_checked_policy(args, model)
    note = (
        f"Plant: {'nominal' if plant == DEFAULT_PARAMS else ', '.join(args.param)}; baselines designed for "
        f"the {'overridden' if args.redesign else 'nominal'} plant; sensors: {args.sensors}."
    )
    env_kwargs = sensor_kwargs(args.sensors)
    summary, _ = run_manual_evaluation(
        controllers, plant, args.out, env_id=args.env, episodes=args.episodes, seed=args.seed,
        plots=not args.no_plots, note=note, progress=lambda s: print(s, file=sys.stderr), **env_kwargs,
    )  # fmt: skip
    print(format_manual_table(summary))
    if args.video:
        from agents.manual_report import episode_profiles
        from agents.video import video_rollouts, write_videos

        ref = {} if "direct" in controllers else make_baselines(design, ["direct"], **kw)
        options = {"profile": episode_profiles(1, args.seed, plant, args.env)[0].pairs()}
        rollouts = video_rollouts(
            {**controllers, **ref}, plant, task.episode_seconds, env_id=args.env, options=options,
            seed=args.seed, **env_kwargs,
        )  # fmt: skip
        paths = write_videos(rollouts, plant, args.out, **video)
        print(f"wrote {', '.join(p.name for p in paths)} to {args.out}")
    wrote = "metrics.json, metrics.md, segments.csv" + ("" if args.no_plots else " and plots")
    print(f"\nwrote {wrote} to {args.out} in {time.perf_counter() - t0:.1f} s")
    return 0


def _per_plant(args, task, t0: float, model: Path | None) -> int:
    """The per-plant report (spec §9) of a random or informed env: ``--episodes`` held-out plants."""
    import math

    from agents.per_plant import format_ratio_table, per_plant_report
    from crane_env.tasks.base import angle_value

    unused = [
        flag
        for flag, given in (
            ("--param", args.param),
            ("--redesign", args.redesign),
            ("--sweep", args.sweep),
            ("--sweep-factors", args.sweep_factors is not None),
            ("--video", args.video),
        )
        if given
    ]
    if unused:
        raise ValueError(
            f"{', '.join(unused)} not for the per-plant report of {args.env} (its plants are drawn; "
            f"use {args.env.replace('Random', '').replace('Informed', '')} for one plant)"
        )
    video_settings(args)  # (refuses --video-* without --video)
    names = parse_controllers(args.controllers, task, PER_PLANT_BASELINES, ALL_BASELINES)
    if args.target_angle is not None and not task.target_position:
        raise ValueError(f"--target-angle is for the move (SlewCraneMove...-v0), not {args.env}")
    angles = (
        [None]
        if args.target_angle is None
        else [math.degrees(angle_value("--target-angle", a)) for a in args.target_angle]
    )
    labels = [""] if angles == [None] else angle_labels(angles)
    if model is None and not args.no_model:
        print(f"note: no shipped model agents/models/ppo_{args.env}.zip; evaluating the baselines only")
    policies = {}
    if model is not None:
        policies["policy"] = load_checked_policy(args, model)
    for deg, label in zip(angles, labels, strict=True):
        out = args.out if len(angles) == 1 else args.out / f"theta_{label}deg"
        options = None if deg is None else {"target_angle": deg}
        result, summary = per_plant_report(
            args.env,
            args.episodes,
            args.seed,
            names,
            policies,
            sensors=args.sensors,
            options=options,
            horizon=args.horizon,
            out_dir=out,
            plots=not args.no_plots,
            progress=lambda s: print(s, file=sys.stderr),
        )
        seeds = f"{args.seed}..{args.seed + args.episodes - 1}"
        head = f"{args.episodes} plants of {args.env} (seeds {seeds}), sensors {args.sensors}"
        print(f"\n## {head}" + ("" if deg is None else f", target angle {label} degrees"))
        print(format_ratio_table(summary))
        lim = result.limits
        print(
            f"\nLP limits (each plant's own): {lim.min():.2f}-{lim.max():.2f} s; draws and LP limits took "
            f"{result.seconds['plants']:.1f} s"
        )
    plots = "" if args.no_plots else " and ratios.png"
    print(
        f"\nwrote metrics.json, metrics.md, plants.csv{plots} to {args.out} in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
