"""Stable-Baselines3 agents for SlewCrane: hyperparameters, environments, callbacks, training, tuning.

``train.py`` is a thin CLI over :func:`train` and :func:`optimize`. A run folder holds:

==================================  ==========================================================
``config.yml``                      the resolved configuration (algorithm, env, hyperparameters)
``model.zip``                       the final model, with ``model_vecnormalize.pkl``
``best_model.zip``                  the best evaluated model (by the yardsticks), with stats
``checkpoints/ckpt_<N>.zip``        periodic checkpoints (and on Ctrl-C), with stats
                                    (``ckpt_<N>_vecnormalize.pkl``, ``ckpt_<N>_replay_buffer.pkl``)
``evaluations.npz``                 EvalCallback's log, plus ``eval_yardsticks.csv``
``metrics.json``, ``metrics.md``    the final evaluation against the baselines, and plots
``.train.lock``                     only while a run writes the folder (:mod:`agents.runs`)
==================================  ==========================================================

The package, from the bottom up (each module imports only those above it in this list):

==============================  ==============================================================
:mod:`agents.rl.algos`          the table of algorithms: class loaders, Optuna search spaces
:mod:`agents.rl.config`         :class:`TrainConfig`, hyperparameters, env arguments, evaluation cases
:mod:`agents.rl.envs`           :func:`make_vec_env`, the training envs
:mod:`agents.rl.model`          the model's arguments and initialisation, saving, resuming
:mod:`agents.rl.callbacks`      checkpoints and the yardstick evaluation (the best-model order)
:mod:`agents.rl.trainer`        :func:`resolve`, :func:`build`, :func:`train`, :func:`final_evaluation`
:mod:`agents.rl.tune`           :func:`optimize` (Optuna)
==============================  ==============================================================

The extensions of the trainer (:mod:`agents.demo_starts`, :mod:`agents.kickstart`,
:mod:`agents.residual`, :mod:`agents.runs`) import :mod:`agents.rl.config`, never the trainer.
This package's names are those of its modules, each imported on first use (:pep:`562`): importing
``agents.rl.config`` does not import the trainer, so the extensions it imports in turn can
import the configuration back without a circle.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Where each name of the package is defined (module of ``agents.rl``: names).
_EXPORTS: dict[str, tuple[str, ...]] = {
    "algos": ("ALGORITHM_SPECS", "ALGORITHM_TABLE", "AlgoSpec", "algorithms", "search_space"),
    "config": (
        "EVAL_ANGLES",
        "EVAL_NOISE_SEED",
        "HYPERPARAMS_DIR",
        "RANDOM_EVAL_PLANTS",
        "SENSING_ARGS",
        "SPECIAL_KEYS",
        "TASK_ARGS",
        "VEC_ENV_KINDS",
        "EvalCase",
        "TrainConfig",
        "_merge",
        "_to_yaml",
        "default_eval_episodes",
        "env_kwargs_of",
        "eval_cases",
        "eval_horizon",
        "eval_plants",
        "frame_stack_of",
        "gym",
        "load_hyperparams",
        "parse_overrides",
        "parse_value",
        "sensing_kwargs",
        "task_of",
    ),
    "envs": ("make_vec_env",),
    "model": (
        "REPLAY_SUFFIX",
        "_activation",
        "_algo_kwargs",
        "_checkpoint_of",
        "_resumed_env",
        "hold_load_action",
        "init_hold_load",
        "save_model",
    ),
    "callbacks": (
        "SPEED_BAR",
        "TARGET_OVER_LP",
        "_callbacks",
        "best_logged_score",
        "on_target_case",
        "selection_score",
        "trial_objective",
    ),
    "trainer": ("_train_in", "build", "final_evaluation", "resolve", "train"),
    "tune": ("open_storage", "optimize", "sample_hyperparams"),
}
_MODULE_OF = {name: module for module, names in _EXPORTS.items() for name in names}

__all__ = sorted(name for name in _MODULE_OF if not name.startswith("_") and name != "gym")


def __getattr__(name: str) -> Any:
    """A name of the package, from its module (imported on first use, then kept here).

    Raises:
        AttributeError: for a name no module of the package exports.
    """
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_MODULE_OF))
