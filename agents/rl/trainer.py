"""The training of one run: :func:`resolve` its hyperparameters, :func:`build` its env, model and
callbacks, :func:`train` it in its run folder, and its :func:`final_evaluation` against the baselines.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from agents.cli import writable_dir
from agents.kickstart import kick_config, kickstart
from agents.policy import load_model, load_policy
from agents.residual import (
    RESIDUAL_CONFLICTS,
    ResidualBase,
    critic_warmup,
    residual_config,
    residual_vec_env,
    zero_action_head,
)
from agents.rl.algos import ALGORITHM_SPECS, algorithms
from agents.rl.callbacks import _callbacks, _progress_log, entropy_schedule
from agents.rl.config import (
    EVAL_NOISE_SEED,
    SPECIAL_KEYS,
    EvalCase,
    TrainConfig,
    _to_yaml,
    default_eval_episodes,
    env_kwargs_of,
    eval_cases,
    eval_horizon,
    eval_plants,
    frame_stack_of,
    load_hyperparams,
    sensing_kwargs,
)
from agents.rl.envs import learner_view, make_vec_env
from agents.rl.model import (
    REPLAY_SUFFIX,
    _algo_kwargs,
    _checkpoint_of,
    _resumed_env,
    hold_load_action,
    init_hold_load,
    save_model,
)
from agents.runs import own_run_dir
from agents.validation import callback_schedules, check_batch_size, check_device, check_hyperparams


def resolve(cfg: TrainConfig) -> tuple[dict[str, Any], int, int]:
    """Hyperparameters, total timesteps and number of envs of a configuration."""
    loaded = load_hyperparams(cfg.algo, cfg.env_id, cfg.hyperparams)
    hp = check_hyperparams(cfg.algo, algorithms()[cfg.algo], loaded, SPECIAL_KEYS)
    n_timesteps = int(cfg.n_timesteps if cfg.n_timesteps is not None else hp["n_timesteps"])
    n_envs = int(cfg.n_envs if cfg.n_envs is not None else hp.get("n_envs", 1))
    frame_stack_of(hp)  # (special keys: checked here too, before any env or LP teacher is built)
    if residual_config(hp.get("residual")) is not None:
        for other in ("kickstart", "hold_load_init", "demo_starts"):
            if hp.get(other):
                raise ValueError(f"residual and {other} cannot be combined ({RESIDUAL_CONFLICTS[other]})")
    for name, value in (("n_timesteps", n_timesteps), ("n_envs", n_envs)):
        if value < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
    if ALGORITHM_SPECS[cfg.algo].on_policy:  # (off-policy: n_steps is the n-step return, not a rollout)
        check_batch_size(hp, n_envs)
    check_device(cfg.device)
    return hp, n_timesteps, n_envs


def build(cfg: TrainConfig, trial=None):
    """Environment, model and callbacks of a run (new, or resumed from ``cfg.resume``)."""
    import torch
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize, unwrap_vec_normalize

    torch.set_num_threads(max(1, int(cfg.torch_threads)))
    hp, n_timesteps, n_envs = resolve(cfg)
    run_dir = cfg.run_dir()
    run_dir.mkdir(parents=True, exist_ok=True)
    env_kwargs = hp.get("env_kwargs") or {}
    venv = make_vec_env(cfg.env_id, n_envs, cfg.vec_env, cfg.seed, env_kwargs, hp.get("demo_starts"))
    venv = learner_view(venv, hp, cfg.env_id, env_kwargs)  # (no bootstrap past a horizon or segment end)
    residual = residual_config(hp.get("residual"))
    if residual is not None:  # (under VecNormalize and the frame stack: they see the base's action too)
        venv = residual_vec_env(venv, ResidualBase(cfg.env_id, env_kwargs, **residual))
    normalize = hp.get("normalize") or {}
    kick = kick_config(hp.get("kickstart"))
    n_stack = frame_stack_of(hp)
    if n_stack > 1 and kick is not None:
        raise ValueError(
            "frame_stack and kickstart cannot be combined (the imitation fits single observations)"
        )
    if cfg.resume:
        ckpt = _checkpoint_of(cfg.resume)
        model, stats = load_model(ckpt, algo=cfg.algo, env=None, device=cfg.device)
        venv = _resumed_env(ckpt, stats, venv, bool(normalize))
        if n_stack > 1:
            venv = VecFrameStack(venv, n_stack)
        try:
            model.set_env(venv)
        except ValueError as exc:
            reason = " ".join(str(exc).split())
            raise ValueError(f"--resume {ckpt}: does not fit this run's env ({reason})") from None
        replay = Path(str(ckpt.with_suffix("")) + REPLAY_SUFFIX)
        if replay.exists() and hasattr(model, "load_replay_buffer"):
            try:
                model.load_replay_buffer(replay)
            except Exception as exc:  # noqa: BLE001 - a corrupted pickle raises anything
                reason = f"{type(exc).__name__}: {exc}"
                raise ValueError(f"{replay}: cannot read the replay buffer ({reason})") from None
    else:
        if normalize:
            venv = VecNormalize(venv, gamma=float(hp.get("gamma", 0.99)), **normalize)
        if n_stack > 1:  # (RL Zoo's frame_stack: over the normalised observations)
            venv = VecFrameStack(venv, n_stack)
        algo_cls = algorithms()[cfg.algo]
        try:
            model = algo_cls(
                hp.get("policy", "MlpPolicy"),
                venv,
                seed=cfg.seed,
                device=cfg.device,
                verbose=cfg.verbose,
                tensorboard_log=str(cfg.tensorboard) if cfg.tensorboard else None,
                **_algo_kwargs(cfg.algo, hp, venv.action_space.shape[0]),
            )
        except (TypeError, ValueError, AssertionError, RuntimeError) as exc:  # e.g. unknown policy_kwargs
            raise ValueError(f"{cfg.algo} rejects the hyperparameters: {type(exc).__name__}: {exc}") from None
        if hp.get("hold_load_init"):
            init_hold_load(model, hold_load_action(cfg.env_id, env_kwargs))
        if residual is not None and residual["zero_init"]:
            zero_action_head(model)
        if kick is not None:
            report = kickstart(model, venv, cfg.env_id, env_kwargs, kick, cfg.seed)
            (run_dir / "kickstart.yml").write_text(yaml.safe_dump(_to_yaml(report), sort_keys=False))
    if kick is not None and isinstance(venv, VecNormalize):
        venv.training = False  # keep the observation statistics the imitation was fitted with

    CheckpointSaver, YardstickEvalCallback = _callbacks()
    # the eval env must be wrapped like the training env for sync_envs_normalization
    eval_kind = "native" if cfg.vec_env == "native" else "dummy"
    eval_env = make_vec_env(cfg.env_id, 1, eval_kind, cfg.seed + 1000, env_kwargs)
    eval_env = learner_view(eval_env, hp, cfg.env_id, env_kwargs)
    eval_base = None if residual is None else ResidualBase(cfg.env_id, env_kwargs, **residual)
    if eval_base is not None:
        eval_env = residual_vec_env(eval_env, eval_base)
    if unwrap_vec_normalize(venv) is not None:  # (under the frame stack, if any)
        stats = {k: v for k, v in normalize.items() if k != "norm_reward"}
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, **stats)
    if n_stack > 1:
        eval_env = VecFrameStack(eval_env, n_stack)
    eval_episodes = cfg.eval_episodes or default_eval_episodes(cfg.env_id)
    cases = eval_cases(cfg.env_id, eval_episodes, cfg.seed, env_kwargs)
    callbacks = [
        CheckpointSaver(run_dir / "checkpoints", cfg.save_freq),
        YardstickEvalCallback(
            eval_env,
            run_dir,
            cases,
            eval_horizon(cfg, cases),
            trial=trial,
            resumed=cfg.resume is not None,
            env_id=cfg.env_id,
            sensing=sensing_kwargs(cfg.env_id, env_kwargs),
            residual=eval_base,  # (the eval env's base: each evaluation restarts it at every episode)
            by_time=env_kwargs_of(cfg.env_id, env_kwargs).get("reward", "aligned") == "aligned",
            eval_freq=max(1, cfg.eval_freq // n_envs) if cfg.eval_freq > 0 else 0,  # 0: never
            n_eval_episodes=eval_episodes,
            deterministic=True,
            verbose=0,
        ),
    ]
    if residual is not None and residual["warmup"]:
        callbacks.append(critic_warmup(residual["warmup"]))
    if "ent_coef" in callback_schedules(hp):  # (a schedule: validated for on-policy algorithms only)
        callbacks.append(entropy_schedule(hp["ent_coef"]))
    if cfg.progress_log is not None and trial is None:  # (after the evaluation: its latest headline)
        callbacks.append(_progress_log()(n_timesteps, cfg.progress_log, evaluation=callbacks[1]))
    resolved = {
        "algo": cfg.algo,
        "env_id": cfg.env_id,
        "seed": cfg.seed,
        "n_timesteps": n_timesteps,
        "n_envs": n_envs,
        "vec_env": cfg.vec_env,
        "device": cfg.device,
        "eval_freq": cfg.eval_freq,
        "eval_episodes": eval_episodes,
        "eval_horizon": eval_horizon(cfg, cases),
        "save_freq": cfg.save_freq,
        "torch_threads": cfg.torch_threads,
        "tensorboard": str(cfg.tensorboard) if cfg.tensorboard else None,
        "resumed_from": str(cfg.resume) if cfg.resume else None,
        "hyperparams": hp,
    }
    (run_dir / "config.yml").write_text(yaml.safe_dump(_to_yaml(resolved), sort_keys=False))
    return model, callbacks, n_timesteps, run_dir


def train(cfg: TrainConfig, trial=None) -> dict[str, Any]:
    """Train one agent; returns a summary (run folder, timesteps, wall time, steps/s, best yardsticks).

    Ctrl-C saves ``checkpoints/ckpt_<N>`` and returns with ``interrupted=True``; ``--resume``
    continues from it with the same step count. The run owns its folder while it runs
    (:func:`agents.runs.own_run_dir`); a start that fails leaves no new folder behind.

    Raises:
        ValueError: for bad hyperparameters, an unwritable ``out``/``tensorboard``, a folder in
            use or holding another run, or an unusable checkpoint (all before training starts).
    """
    resolve(cfg)  # every hyperparameter checked before anything is created
    run_dir = cfg.run_dir()
    if cfg.tensorboard:
        writable_dir(cfg.tensorboard, "--tensorboard")
    created = not run_dir.exists()
    writable_dir(run_dir, "--out")
    try:
        with own_run_dir(
            run_dir,
            resume=cfg.resume is not None,
            overwrite=cfg.overwrite,
            resumed_from=cfg.resume,
            default_folder=not cfg.out and not cfg.resume,
        ):
            return _train_in(cfg, trial)
    except BaseException:
        if created and not (run_dir / "config.yml").exists():  # no run folder left behind by a failed start
            shutil.rmtree(run_dir, ignore_errors=True)
        raise


def _train_in(cfg: TrainConfig, trial=None) -> dict[str, Any]:
    """:func:`train` in its (owned) run folder."""
    model, callbacks, n_timesteps, run_dir = build(cfg, trial)
    remaining = n_timesteps - model.num_timesteps
    note = rounding_note(model, n_timesteps, remaining)
    if note:
        print(note)
    start_steps, t0 = model.num_timesteps, time.perf_counter()
    interrupted = False
    try:
        if remaining > 0:
            model.learn(
                total_timesteps=remaining,
                callback=callbacks,
                progress_bar=cfg.progress_bar,
                reset_num_timesteps=cfg.resume is None,
                tb_log_name=f"{cfg.algo}_{cfg.env_id}_{cfg.seed}",
            )
    except KeyboardInterrupt:
        interrupted = True
    wall = time.perf_counter() - t0
    if interrupted:
        path = save_model(model, run_dir / "checkpoints" / f"ckpt_{model.num_timesteps}", replay_buffer=True)
        print(
            f"\ninterrupted at {model.num_timesteps} steps; saved {path}\n"
            f"resume with: python train.py --resume {run_dir}",
            file=sys.stderr,
        )
    else:
        save_model(model, run_dir / "model")
        if not (run_dir / "best_model.zip").exists():
            save_model(model, run_dir / "best_model")
    summary = {
        "run_dir": str(run_dir),
        "interrupted": interrupted,
        "timesteps": int(model.num_timesteps),
        "wall_time_s": wall,
        "steps_per_s": (model.num_timesteps - start_steps) / wall if wall > 0 else float("nan"),
        "best_eval": callbacks[1].best_summary,
    }
    if not interrupted and cfg.final_evaluation and trial is None:
        summary["metrics"] = final_evaluation(run_dir, cfg)
    (run_dir / "summary.yml").write_text(yaml.safe_dump(_to_yaml(summary), sort_keys=False))
    return summary


def rounding_note(model, n_timesteps: int, remaining: int) -> str | None:
    """The line saying that an on-policy run trains whole rollouts (``n_steps x n_envs`` steps each),
    so beyond ``-n`` when it is not a multiple of one; ``None`` when nothing is rounded."""
    n_steps = getattr(model, "n_steps", None)
    if remaining <= 0 or not isinstance(n_steps, int) or not hasattr(model, "rollout_buffer"):
        return None
    rollout = n_steps * int(model.n_envs)
    total = model.num_timesteps + -(-remaining // rollout) * rollout
    if total == n_timesteps:
        return None
    return (
        f"note: -n {n_timesteps} rounded up to {total} (whole rollouts of n_steps x n_envs = "
        f"{n_steps} x {model.n_envs} = {rollout})"
    )


def final_evaluation(run_dir: Path, cfg: TrainConfig) -> dict[str, dict]:
    """The run's best model against every baseline of its task (metrics.json, metrics.md, plots in
    ``run_dir``; the move at 90 degrees)."""
    from agents.baselines import make_baselines
    from agents.evaluation import env_task, nominal_env_id, run_evaluation

    task = env_task(cfg.env_id)
    case = EvalCase(eval_plants(cfg.env_id, 1, cfg.seed)[0], 90.0 if task.target_position else None)
    hp = load_hyperparams(cfg.algo, cfg.env_id, cfg.hyperparams)
    sensing = sensing_kwargs(cfg.env_id, hp.get("env_kwargs"))
    # the baselines know the sensors they see (the full-state ones filter non-ideal readings)
    sensors = sensing.get("sensors")
    controllers = dict(make_baselines(case.plant, task=task, theta=case.theta, sensors=sensors))
    controllers["policy"] = load_policy(run_dir / "best_model.zip")
    return run_evaluation(
        controllers,
        case.plant,
        run_dir,
        horizon=eval_horizon(cfg, [case]),
        env_id=nominal_env_id(cfg.env_id),
        options=case.options,
        seed=EVAL_NOISE_SEED,
        **sensing,
    )
