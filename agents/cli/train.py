"""Train a Stable-Baselines3 agent that starts, stops or moves the slewing crane without sway
(``slewcrane-train``, or ``python train.py`` in a checkout).

    python train.py --algo ppo                      # the default PPO run (runs/ppo_SlewCrane-v1_0)
    python train.py --algo sac -n 200000 --seed 1
    python train.py --algo ppo --hyperparams learning_rate:1e-4 \\
        policy_kwargs.net_arch:"{pi: [128,128], vf: [128,128]}"
    python train.py --resume runs/ppo_SlewCrane-v1_0                   # continue from the latest checkpoint
    python train.py --algo ppo --optimize --n-trials 20 --storage sqlite:///tune.db -n 1000000

A thin CLI over :mod:`agents.rl`; see the README for what a run folder holds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

#: Flags a resumed run may set; the others come from its config.yml (agents.runs.resumed_config).
RESUME_FLAGS = (
    "resume",
    "n_timesteps",
    "out",
    "device",
    "progress_bar",
    "torch_threads",
    "no_final_eval",
    "verbose",
)

#: Plain progress lines when the output is not a terminal: every 10 % of the steps, at least this
#: many seconds apart (agents.rl.callbacks.progress_line).
PROGRESS_LOG_INTERVAL = 30.0


def build_parser() -> argparse.ArgumentParser:
    from agents.cli import horizon, integer, positive_int, seed
    from agents.evaluation import env_ids
    from agents.rl.algos import algorithms
    from agents.rl.config import VEC_ENV_KINDS, TrainConfig

    d = TrainConfig()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", default=d.algo, choices=sorted(algorithms()), help="RL algorithm")
    ap.add_argument(
        "--env",
        default=d.env_id,
        choices=env_ids(),
        help="environment id (a task's env or its Random version)",
    )
    ap.add_argument(
        "-n",
        "--n-timesteps",
        type=positive_int,
        default=None,
        help="total env steps (default: hyperparameter file)",
    )
    ap.add_argument("--seed", type=seed, default=d.seed, help="random seed")
    ap.add_argument(
        "--n-envs", type=positive_int, default=None, help="parallel envs (default: hyperparameter file)"
    )
    ap.add_argument(
        "--vec-env",
        default=d.vec_env,
        choices=VEC_ENV_KINDS,
        help="vectorisation: native numpy batch, or SB3's",
    )
    ap.add_argument(
        "--eval-freq", type=integer, default=d.eval_freq, help="evaluate every N env steps (<= 0: never)"
    )
    ap.add_argument(
        "--eval-episodes",
        type=positive_int,
        default=d.eval_episodes,
        help="episodes (plants) per evaluation (default: 1; 8 on a randomised env)",
    )
    ap.add_argument(
        "--eval-horizon", type=horizon, default=d.eval_horizon, help="evaluation rollout length [s]"
    )
    ap.add_argument(
        "--save-freq", type=integer, default=d.save_freq, help="checkpoint every N env steps (<= 0: never)"
    )
    ap.add_argument(
        "--out",
        type=Path,
        default=None,
        help="run folder (default: runs/<algo>_<env>_<seed>); one run owns it (a lock)",
    )
    ap.add_argument(
        "--overwrite",
        action="store_true",
        help="a new run may replace the run already in --out (its files are removed)",
    )
    ap.add_argument(
        "--resume",
        type=Path,
        default=None,
        help="run folder (its latest checkpoint) or checkpoint zip to continue from, "
        "with the run's own configuration (config.yml); only -n, --out, --device, --torch-threads, "
        "--progress-bar, --no-final-eval, -v may be given with it",
    )
    ap.add_argument(
        "--device", default=d.device, help="torch device (cpu by default; small MLPs train fastest there)"
    )
    ap.add_argument(
        "--progress-bar",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="show a progress bar (default: on in a terminal; elsewhere, without it, a plain "
        "progress line every 10%% of the steps, at least 30 s apart)",
    )
    ap.add_argument("--tensorboard", type=Path, default=None, help="TensorBoard log folder")
    ap.add_argument(
        "--hyperparams",
        nargs="+",
        default=[],
        metavar="KEY:VALUE",
        help="override hyperparameters (dots address nested keys)",
    )
    ap.add_argument(
        "--torch-threads", type=positive_int, default=d.torch_threads, help="torch intra-op threads"
    )
    ap.add_argument(
        "--no-final-eval", action="store_true", help="skip the final evaluation against the baselines"
    )
    ap.add_argument("-v", "--verbose", type=integer, default=d.verbose, help="SB3 verbosity")
    ap.add_argument(
        "--optimize", action="store_true", help="tune hyperparameters with Optuna instead of one run"
    )
    ap.add_argument("--n-trials", type=positive_int, default=10, help="Optuna trials (with --optimize)")
    ap.add_argument(
        "--storage", default=None, help="Optuna storage URL (default: sqlite file in the run folder)"
    )
    ap.add_argument("--study-name", default=None, help="Optuna study name (default: <algo>_<env>)")
    ap.add_argument(
        "--heartbeat",
        type=positive_int,
        default=60,
        help="Optuna heartbeat [s]: a trial silent for twice that (its worker died) is marked FAIL",
    )
    return ap


def _given(ap: argparse.ArgumentParser, argv: list[str] | None) -> set[str]:
    """The destinations of the flags given on the command line (not left at their defaults)."""
    unset = object()
    probe = build_parser()
    probe.set_defaults(**{a.dest: unset for a in probe._actions if a.dest != "help"})
    ns = probe.parse_args(argv)
    return {k for k, v in vars(ns).items() if v is not unset}


def catch_ctrl_c() -> None:
    """Make SIGINT (Ctrl-C) raise ``KeyboardInterrupt`` even where it was inherited as ignored (a job
    started in the background of a non-interactive shell, a test runner's worker), so that an
    interrupted training always saves its checkpoint rather than running on."""
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def main(argv: list[str] | None = None) -> int:
    from agents.cli import run_main

    catch_ctrl_c()
    ap = build_parser()
    args = ap.parse_args(argv)
    if args.resume is not None:
        extra = sorted(_given(ap, argv) - set(RESUME_FLAGS))
        if extra:
            ap.error(
                f"--resume continues the run with its own configuration (config.yml); "
                f"drop {', '.join('--' + e.replace('_', '-') for e in extra)}"
            )
        if args.optimize:
            ap.error("--resume and --optimize cannot be combined")
    if args.optimize and args.eval_freq <= 0:
        ap.error("--optimize needs evaluations (--eval-freq > 0): a trial's score is its best evaluation")
    return run_main(ap.prog, lambda: _main(args))


def _main(args: argparse.Namespace) -> int:
    from agents.rl.config import TrainConfig, parse_overrides
    from agents.rl.trainer import train
    from agents.rl.tune import optimize
    from agents.runs import resumed_config

    progress = sys.stdout.isatty() if args.progress_bar is None else args.progress_bar
    # not a terminal (make train > train.log) and no bar: plain progress lines instead
    log_every = PROGRESS_LOG_INTERVAL if not progress and not sys.stdout.isatty() else None
    if args.resume is not None:
        changes = {
            "progress_bar": progress,
            "progress_log": log_every,
            "final_evaluation": not args.no_final_eval,
            "verbose": args.verbose,
            "device": args.device,
            "torch_threads": args.torch_threads,
        }
        if args.n_timesteps is not None:
            changes["n_timesteps"] = args.n_timesteps
        if args.out is not None:
            changes["out"] = args.out
        cfg = resumed_config(args.resume, **changes)
    else:
        cfg = TrainConfig(
            algo=args.algo,
            env_id=args.env,
            n_timesteps=args.n_timesteps,
            seed=args.seed,
            n_envs=args.n_envs,
            vec_env=args.vec_env,
            eval_freq=args.eval_freq,
            eval_episodes=args.eval_episodes,
            eval_horizon=args.eval_horizon,
            save_freq=args.save_freq,
            out=args.out,
            device=args.device,
            progress_bar=progress,
            progress_log=log_every,
            tensorboard=args.tensorboard,
            hyperparams=parse_overrides(args.hyperparams),
            torch_threads=args.torch_threads,
            final_evaluation=not args.no_final_eval,
            verbose=args.verbose,
            overwrite=args.overwrite,
        )
    if args.optimize:
        study = optimize(cfg, args.n_trials, args.storage, args.study_name, heartbeat=args.heartbeat)
        done = [t for t in study.trials if t.value is not None]
        if not done:
            raise ValueError(
                f"no trial of study {study.study_name} finished; see the trials' folders in {cfg.run_dir()}"
            )
        print(
            f"best trial {study.best_trial.number}: time_to_usable {study.best_value:.2f} s, params "
            f"{study.best_params}"
        )
        return 0
    summary = train(cfg)
    if summary["interrupted"]:
        return 130
    print(
        f"trained {summary['timesteps']} steps in {summary['wall_time_s']:.0f} s "
        f"({summary['steps_per_s']:.0f} steps/s); run folder {summary['run_dir']}"
    )
    if "metrics" in summary:
        from agents.evaluation import format_table

        print(format_table(summary["metrics"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
