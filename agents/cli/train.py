"""Train a Stable-Baselines3 agent that starts the slewing crane without sway
(``slewcrane-train``, or ``python train.py`` in a checkout).

    python train.py --algo ppo                      # the default PPO run (runs/ppo_SlewCrane-v0_0)
    python train.py --algo sac -n 200000 --seed 1
    python train.py --algo ppo --hyperparams learning_rate:1e-4 policy_kwargs.net_arch:"{pi: [128,128], vf: [128,128]}"
    python train.py --algo ppo --resume runs/ppo_SlewCrane-v0_0        # continue from the latest checkpoint
    python train.py --algo ppo --optimize --n-trials 20 --storage sqlite:///tune.db -n 1000000

A thin CLI over :mod:`agents.rl`; see the README for what a run folder holds.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def build_parser() -> argparse.ArgumentParser:
    from agents.evaluation import env_ids
    from agents.rl import VEC_ENV_KINDS, TrainConfig, algorithms

    d = TrainConfig()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--algo", default=d.algo, choices=sorted(algorithms()), help="RL algorithm")
    ap.add_argument("--env", default=d.env_id, choices=env_ids(), help="environment id (a task's env or its Random version)")
    ap.add_argument("-n", "--n-timesteps", type=int, default=None, help="total env steps (default: hyperparameter file)")
    ap.add_argument("--seed", type=int, default=d.seed, help="random seed")
    ap.add_argument("--n-envs", type=int, default=None, help="parallel envs (default: hyperparameter file)")
    ap.add_argument("--vec-env", default=d.vec_env, choices=VEC_ENV_KINDS, help="vectorisation: native numpy batch, or SB3's")
    ap.add_argument("--eval-freq", type=int, default=d.eval_freq, help="evaluate every N env steps (<= 0: never)")
    ap.add_argument("--eval-episodes", type=int, default=d.eval_episodes, help="episodes (plants) per evaluation")
    ap.add_argument("--eval-horizon", type=float, default=d.eval_horizon, help="evaluation rollout length [s]")
    ap.add_argument("--save-freq", type=int, default=d.save_freq, help="checkpoint every N env steps (<= 0: never)")
    ap.add_argument("--out", type=Path, default=None, help="run folder (default: runs/<algo>_<env>_<seed>)")
    ap.add_argument("--resume", type=Path, default=None, help="checkpoint zip or run folder to continue from")
    ap.add_argument("--device", default=d.device, help="torch device (cpu by default; small MLPs train fastest there)")
    ap.add_argument("--progress-bar", action=argparse.BooleanOptionalAction, default=None,
                    help="show a progress bar (default: on in a terminal)")
    ap.add_argument("--tensorboard", type=Path, default=None, help="TensorBoard log folder")
    ap.add_argument("--hyperparams", nargs="+", default=[], metavar="KEY:VALUE",
                    help="override hyperparameters (dots address nested keys)")
    ap.add_argument("--torch-threads", type=int, default=d.torch_threads, help="torch intra-op threads")
    ap.add_argument("--no-final-eval", action="store_true", help="skip the final evaluation against the baselines")
    ap.add_argument("-v", "--verbose", type=int, default=d.verbose, help="SB3 verbosity")
    ap.add_argument("--optimize", action="store_true", help="tune hyperparameters with Optuna instead of one run")
    ap.add_argument("--n-trials", type=int, default=10, help="Optuna trials (with --optimize)")
    ap.add_argument("--storage", default=None, help="Optuna storage URL (default: sqlite file in the run folder)")
    ap.add_argument("--study-name", default=None, help="Optuna study name (default: <algo>_<env>)")
    return ap


def main(argv: list[str] | None = None) -> int:
    from agents.rl import TrainConfig, optimize, parse_overrides, train

    args = build_parser().parse_args(argv)
    try:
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
            resume=args.resume,
            device=args.device,
            progress_bar=sys.stdout.isatty() if args.progress_bar is None else args.progress_bar,
            tensorboard=args.tensorboard,
            hyperparams=parse_overrides(args.hyperparams),
            torch_threads=args.torch_threads,
            final_evaluation=not args.no_final_eval,
            verbose=args.verbose,
        )
        if args.optimize:
            study = optimize(cfg, args.n_trials, args.storage, args.study_name)
            print(f"best trial {study.best_trial.number}: time_to_usable {study.best_value:.2f} s, params {study.best_params}")
            return 0
        summary = train(cfg)
    except ValueError as exc:
        print(f"{build_parser().prog}: error: {exc}", file=sys.stderr)
        return 2
    if summary["interrupted"]:
        return 130
    print(f"trained {summary['timesteps']} steps in {summary['wall_time_s']:.0f} s "
          f"({summary['steps_per_s']:.0f} steps/s); run folder {summary['run_dir']}")
    if "metrics" in summary:
        from agents.evaluation import format_table

        print(format_table(summary["metrics"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
