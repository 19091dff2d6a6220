"""Hyperparameter tuning with Optuna: :func:`optimize` a study whose trials are runs of
:func:`agents.rl.trainer.train`, over the search space of :mod:`agents.rl.algos`, on a local
SQLite file or a shared database (:func:`open_storage`).
"""

from __future__ import annotations

import dataclasses
import os
import socket
import warnings
from typing import Any

from agents.cli import writable_dir
from agents.rl.algos import ALGORITHM_SPECS, COMMON_SEARCH, NET_WIDTH, search_space
from agents.rl.callbacks import trial_objective
from agents.rl.config import TrainConfig, _merge, eval_cases, eval_horizon, load_hyperparams
from agents.rl.trainer import resolve, train


def sample_hyperparams(trial, algo: str) -> dict[str, Any]:
    """Optuna search space (RL Zoo's style), as overrides of the YAML hyperparameters.

    Args:
        trial: the Optuna trial that draws the values.
        algo: the algorithm, whose search space (:func:`agents.rl.algos.search_space`) is drawn
            after the common one (:data:`~agents.rl.algos.COMMON_SEARCH`, the network width).

    Returns:
        The drawn hyperparameters, nested by their dotted keys (``policy_kwargs.net_arch``).
    """
    hp: dict[str, Any] = {}
    for key, draw in COMMON_SEARCH:
        _put(hp, key, draw.draw(trial, 0))
    width = NET_WIDTH.draw(trial, 0)
    for key, draw in search_space(algo):
        _put(hp, key, draw.draw(trial, width))
    return hp


def _put(hp: dict[str, Any], key: str, value: Any) -> None:
    """``hp[a][b] = value`` for the dotted ``key`` ``a.b``."""
    *parents, leaf = key.split(".")
    node = hp
    for part in parents:
        node = node.setdefault(part, {})
    node[leaf] = value


def _batch_fitted(cfg: TrainConfig) -> TrainConfig:
    """``cfg`` with its ``batch_size`` lowered to one rollout (``n_steps * n_envs``) if larger: a
    trial's drawn ``n_steps`` or ``--n-envs`` may make the file's batch too large (which
    :func:`agents.rl.trainer.resolve` refuses for a single run). An off-policy algorithm has no
    rollout (its ``n_steps`` is SB3's n-step return): its ``cfg`` as it is."""
    hp = load_hyperparams(cfg.algo, cfg.env_id, cfg.hyperparams)
    if not ALGORITHM_SPECS[cfg.algo].on_policy:
        return cfg
    n_envs = cfg.n_envs if cfg.n_envs is not None else hp.get("n_envs", 1)
    n_steps, batch = hp.get("n_steps"), hp.get("batch_size")
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (n_steps, batch, n_envs)):
        return cfg  # (resolve names a bad value)
    if batch <= n_steps * n_envs:
        return cfg
    return dataclasses.replace(cfg, hyperparams={**cfg.hyperparams, "batch_size": n_steps * n_envs})


def make_sampler(seed: int):
    """Optuna's ``TPESampler`` whose random state is seeded per trial, from ``seed`` and the trial's
    number (unique in a study): workers started with the same ``--seed`` on one shared study draw
    different hyperparameters (one ``TPESampler(seed=...)`` per worker would repeat the same draws),
    while a study run by one worker is still reproducible."""
    import optuna

    class PerTrialSeededTPESampler(optuna.samplers.TPESampler):
        def before_trial(self, study, trial) -> None:
            trial_seed = (int(seed) * 1_000_003 + int(trial.number)) % 2**32
            self._rng.rng.seed(trial_seed)
            self._random_sampler._rng.rng.seed(trial_seed)
            super().before_trial(study, trial)

    return PerTrialSeededTPESampler(seed=seed)


def open_storage(url: str, heartbeat: int = 60):
    """Optuna's ``RDBStorage`` at ``url`` with a heartbeat: a trial whose process died (no beat for
    ``2 * heartbeat`` s) is marked ``FAIL`` by the next worker that starts a trial, instead of
    staying ``RUNNING`` for ever.

    Raises:
        ValueError: naming the URL, if it is malformed, its database driver is not installed or
            the database cannot be reached.
    """
    import optuna

    if isinstance(heartbeat, bool) or not isinstance(heartbeat, int) or heartbeat < 1:
        raise ValueError(f"--heartbeat must be a whole number of seconds >= 1, got {heartbeat!r}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # (heartbeat_interval)
            return optuna.storages.RDBStorage(url, heartbeat_interval=heartbeat, grace_period=2 * heartbeat)
    except ImportError as exc:
        raise ValueError(f"--storage {url}: its database driver is not installed ({exc})") from None
    # (SQLAlchemy: ArgumentError for a malformed URL, OperationalError for an unreachable database)
    except Exception as exc:  # noqa: BLE001
        reason = " ".join(str(getattr(exc, "orig", None) or exc).split())[:300]
        reason = f"{type(exc).__name__}: {reason}"
        raise ValueError(f"--storage {url}: cannot open the Optuna storage ({reason})") from None


def optimize(
    cfg: TrainConfig,
    n_trials: int,
    storage: str | None = None,
    study_name: str | None = None,
    heartbeat: int = 60,
):
    """An Optuna study minimising the mean ``time_to_usable`` of the best evaluated model per trial.

    ``storage`` is any Optuna RDB storage URL: a local SQLite file by default, or a database URL
    (e.g. ``postgresql://user@host/db``) shared by several machines running the same study name.
    Each trial trains in ``<out>/trial_<N>``. A worker that dies mid-trial stops its heartbeat
    (every ``heartbeat`` s): another worker marks that trial ``FAIL`` and the study goes on.

    Raises:
        ValueError: for a meaningless setting (no evaluations, no trials) or an unusable storage.
    """
    import optuna

    if isinstance(n_trials, bool) or not isinstance(n_trials, int) or n_trials < 1:
        raise ValueError(f"--n-trials must be >= 1, got {n_trials!r}")
    if cfg.eval_freq <= 0:
        raise ValueError(
            "--optimize needs evaluations (--eval-freq > 0): a trial's score is its best evaluation"
        )

    resolve(_batch_fitted(cfg))
    base = cfg.run_dir()
    shared = open_storage(storage, heartbeat) if storage else None  # (checked before any folder is made)
    writable_dir(base, "--out")
    storage = shared or open_storage(f"sqlite:///{(base / 'optuna.db').resolve()}", heartbeat)
    study = optuna.create_study(
        study_name=study_name or f"{cfg.algo}_{cfg.env_id}",
        storage=storage,
        load_if_exists=True,
        direction="minimize",
        sampler=make_sampler(cfg.seed),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=3, n_warmup_steps=0),
    )

    def objective(trial) -> float:
        trial.set_user_attr("worker", f"{socket.gethostname()}:{os.getpid()}")  # which process ran it
        tcfg = dataclasses.replace(
            cfg,
            out=base / f"trial_{trial.number}",
            hyperparams=_merge(cfg.hyperparams, sample_hyperparams(trial, cfg.algo)),
            final_evaluation=False,
            progress_bar=False,
            resume=None,
            overwrite=True,  # trial numbers are the study's: a folder trial_<N> left there is a stale one
        )
        summary = train(_batch_fitted(tcfg), trial=trial)
        if summary["best_eval"]:
            return trial_objective(summary["best_eval"])
        return eval_horizon(cfg, eval_cases(cfg.env_id, 1, cfg.seed))

    study.optimize(objective, n_trials=int(n_trials))
    return study
