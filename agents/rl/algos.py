"""The one table of the SB3 / sb3-contrib algorithms: how to load each, whether ``train.py`` trains
it, and its Optuna search space.

:data:`ALGORITHM_TABLE` is in the order :func:`agents.policy.load_model` tries the classes when a
model names none (:data:`agents.policy.ALGO_ORDER`); :func:`algorithms` is its trainable rows,
each with a hyperparameter file ``agents/hyperparams/<name>.yml``. The classes are imported only
when asked for (SB3 and torch are slow to import).

A search space is a sequence of ``(key, draw)``: ``key`` the hyperparameter it sets (dots address
sub-keys, as ``--hyperparams`` does), ``draw`` an Optuna suggestion (:class:`Float`,
:class:`Categorical`) or the network of the trial's width (:class:`NetArch`). The draws are made
in that order, after the ones every algorithm shares (:data:`COMMON_SEARCH`, :data:`NET_WIDTH`).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Float:
    """``trial.suggest_float(name, low, high, log=log)``."""

    name: str
    low: float
    high: float
    log: bool = False

    def draw(self, trial, width: int) -> float:
        """The trial's value (``width`` unused)."""
        return trial.suggest_float(self.name, self.low, self.high, log=self.log)


@dataclass(frozen=True)
class Categorical:
    """``trial.suggest_categorical(name, choices)``."""

    name: str
    choices: tuple

    def draw(self, trial, width: int) -> Any:
        """The trial's value (``width`` unused)."""
        return trial.suggest_categorical(self.name, list(self.choices))


@dataclass(frozen=True)
class NetArch:
    """The ``net_arch`` of two hidden layers of the trial's width: separate actor and critic
    networks (``{pi: [w, w], vf: [w, w]}``, ``split``) or one list ``[w, w]``."""

    split: bool

    def draw(self, trial, width: int) -> Any:
        """The architecture for ``width`` (no suggestion of its own)."""
        return {"pi": [width, width], "vf": [width, width]} if self.split else [width, width]


#: The draws every algorithm's search makes first, and the network width its ``NetArch`` uses.
COMMON_SEARCH = (
    ("learning_rate", Float("learning_rate", 5e-5, 2e-3, log=True)),
    ("gamma", Categorical("gamma", (0.99, 0.995, 0.998))),
)
NET_WIDTH = Categorical("net_width", (64, 128, 256))
#: The on-policy algorithms' rollouts and Gaussian policy (A2C's whole search).
ON_POLICY_SEARCH = (
    ("n_steps", Categorical("n_steps", (64, 128, 256, 512))),
    ("gae_lambda", Categorical("gae_lambda", (0.9, 0.95, 0.98))),
    ("policy_kwargs.net_arch", NetArch(split=True)),
    ("policy_kwargs.log_std_init", Float("log_std_init", -2.5, 0.0)),
)
#: The minibatch of PPO and TRPO.
ROLLOUT_BATCH = (("batch_size", Categorical("batch_size", (256, 512, 1024, 2048))),)
#: The off-policy algorithms' search (replay minibatch, target networks' update, one shared network).
OFF_POLICY_SEARCH = (
    ("batch_size", Categorical("batch_size", (128, 256, 512))),
    ("tau", Categorical("tau", (0.005, 0.01, 0.02))),
    ("policy_kwargs.net_arch", NetArch(split=False)),
)
PPO_SEARCH = (
    ON_POLICY_SEARCH
    + ROLLOUT_BATCH
    + (
        ("clip_range", Categorical("clip_range", (0.1, 0.2, 0.3))),
        ("n_epochs", Categorical("n_epochs", (5, 10, 20))),
        ("ent_coef", Float("ent_coef", 1e-8, 1e-2, log=True)),
    )
)


@dataclass(frozen=True)
class AlgoSpec:
    """One algorithm of the table.

    Attributes:
        name: its name (``--algo``, the ``algo`` of a run's ``config.yml``), lower case.
        module: the package that has its class (``stable_baselines3``, ``sb3_contrib``).
        class_name: the class's name there.
        trainable: whether ``train.py`` trains it (it has ``agents/hyperparams/<name>.yml``).
        on_policy: whether it learns from rollouts of its current Gaussian policy (its policy's
            ``action_net`` is the mean action: the hold-load initialisation's bias, a residual
            policy's zeroed head, a kick-start's imitation) rather than from a replay buffer.
        search: its Optuna search space (see the module docstring); empty if it is not tuned.
    """

    name: str
    module: str
    class_name: str
    trainable: bool = True
    on_policy: bool = False
    search: tuple = ()

    def load(self) -> type:
        """The algorithm's class (importing its package).

        Raises:
            ImportError: if the package or the class is not installed.
        """
        cls = getattr(importlib.import_module(self.module), self.class_name, None)
        if cls is None:
            raise ImportError(f"{self.module} has no {self.class_name} (algorithm {self.name!r})")
        return cls


#: Every algorithm, in the order a model that names none is tried with.
ALGORITHM_TABLE: tuple[AlgoSpec, ...] = (
    AlgoSpec("ppo", "stable_baselines3", "PPO", on_policy=True, search=PPO_SEARCH),
    AlgoSpec("sac", "stable_baselines3", "SAC", search=OFF_POLICY_SEARCH),
    AlgoSpec("td3", "stable_baselines3", "TD3", search=OFF_POLICY_SEARCH),
    AlgoSpec("tqc", "sb3_contrib", "TQC", search=OFF_POLICY_SEARCH),
    AlgoSpec("a2c", "stable_baselines3", "A2C", on_policy=True, search=ON_POLICY_SEARCH),
    AlgoSpec("trpo", "sb3_contrib", "TRPO", on_policy=True, search=ON_POLICY_SEARCH + ROLLOUT_BATCH),
    AlgoSpec("ddpg", "stable_baselines3", "DDPG", trainable=False),
    AlgoSpec("ars", "sb3_contrib", "ARS", trainable=False),
    AlgoSpec(
        "recurrentppo", "sb3_contrib", "RecurrentPPO", on_policy=True, search=ON_POLICY_SEARCH + ROLLOUT_BATCH
    ),
    AlgoSpec("crossq", "sb3_contrib", "CrossQ", trainable=False),
)
#: The table by name.
ALGORITHM_SPECS: dict[str, AlgoSpec] = {s.name: s for s in ALGORITHM_TABLE}
#: The names of the trainable algorithms, in the table's order.
TRAINABLE: tuple[str, ...] = tuple(s.name for s in ALGORITHM_TABLE if s.trainable)


def algorithms() -> dict[str, type]:
    """The trainable algorithms by name: SB3's and sb3-contrib's that suit a continuous action."""
    return {name: ALGORITHM_SPECS[name].load() for name in TRAINABLE}


def search_space(algo: str) -> tuple:
    """The Optuna search space of ``algo`` after the common draws (an algorithm outside the table:
    the off-policy one)."""
    spec = ALGORITHM_SPECS.get(algo)
    return OFF_POLICY_SEARCH if spec is None else spec.search
