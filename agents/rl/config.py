"""The configuration of a training run: :class:`TrainConfig`, its hyperparameters and evaluations.

The lowest module of :mod:`agents.rl`: what a run is (its flags, its hyperparameters from
``agents/hyperparams/<algo>.yml`` with ``--hyperparams`` overrides, its env's arguments) and what
it is evaluated on (:class:`EvalCase`, :func:`eval_cases`). The extensions of the trainer
(:mod:`agents.demo_starts`, :mod:`agents.kickstart`, :mod:`agents.residual`, :mod:`agents.runs`)
import this module, never the trainer (:mod:`agents.rl.trainer`).
"""

from __future__ import annotations

import ast
import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from agents.rl.algos import algorithms
from crane_env.tasks import TASKS

HYPERPARAMS_DIR = Path(__file__).resolve().parent.parent / "hyperparams"
#: Hyperparameter keys handled by the trainer rather than passed to the algorithm's constructor.
SPECIAL_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "hold_load_init",
    "noise_type",
    "noise_std",
    "env_kwargs",
    "demo_starts",
    "kickstart",
    "frame_stack",
    "residual",
    "horizon_terminal",
    "segment_terminal",
)
VEC_ENV_KINDS = ("native", "dummy", "subproc")
#: The env arguments that set what a policy observes (crane_env.sensors), kept by its evaluations.
SENSING_ARGS = ("sensors", "informed")
#: Plants per evaluation of a randomised env (train.py's --eval-episodes default there).
RANDOM_EVAL_PLANTS = 8
#: Reset seed of the evaluations' first episode (the sensors' noise; evaluation plants have their own seeds).
EVAL_NOISE_SEED = 5000
#: The move's evaluation target angles [degrees] (spec §8: 15-180; the issue's bars at 30, 90, 180).
EVAL_ANGLES = (30.0, 90.0, 180.0)
#: Constructor arguments of a task's env that configure its task (every task's fields: the move's angles).
TASK_ARGS = tuple(dict.fromkeys(f.name for t in TASKS.values() for f in dataclasses.fields(t)))


@dataclass(frozen=True)
class EvalCase:
    """One evaluation episode: a plant and, for the move, a target angle [degrees]."""

    plant: Any
    angle: float | None = None

    @property
    def theta(self) -> float:
        """The target angle [rad] (0 without one)."""
        return 0.0 if self.angle is None else math.radians(self.angle)

    @property
    def options(self) -> dict[str, float] | None:
        """The reset options of the episode."""
        return None if self.angle is None else {"target_angle": self.angle}


# ----------------------------------------------------------------------------- hyperparameters
def parse_value(text: str) -> Any:
    """Parse a command-line value: numbers (``3e-4`` too), booleans, lists/dicts (YAML or Python)."""
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        try:
            return ast.literal_eval(text)
        except (ValueError, SyntaxError):
            return text


def parse_overrides(items: list[str] | None) -> dict[str, Any]:
    """``["key:value", "policy_kwargs.net_arch:[128,128]"]`` -> nested dict (dots address sub-keys)."""
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition(":")
        if not sep or not key:
            raise ValueError(f"--hyperparams expects key:value, got {item!r}")
        *parents, leaf = key.split(".")
        node = out
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = parse_value(value)
    return out


def _merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for k, v in extra.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def load_hyperparams(algo: str, env_id: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Hyperparameters of ``algo`` for ``env_id`` from ``agents/hyperparams/<algo>.yml``, with overrides."""
    path = HYPERPARAMS_DIR / f"{algo}.yml"
    if algo not in algorithms():
        raise ValueError(f"unknown algo {algo!r}; choose from {sorted(algorithms())}")
    table = yaml.safe_load(path.read_text())
    if env_id not in table:
        raise ValueError(f"{path.name} has no hyperparameters for env {env_id!r} (has: {sorted(table)})")
    return _merge(table[env_id], overrides or {})


# ----------------------------------------------------------------------------- environments
def task_of(env_id: str, kwargs: dict[str, Any] | None = None):
    """The task of ``env_id``, configured by the task arguments in ``kwargs`` (popped: the move's
    ``target_angle``, ``target_angle_range``)."""
    from agents.evaluation import env_task
    from crane_env.tasks import make_task

    task = env_task(env_id)
    args = {k: kwargs.pop(k) for k in TASK_ARGS if kwargs is not None and k in kwargs}
    return make_task(task.name, **args) if args else task


def env_kwargs_of(env_id: str, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """The registered kwargs of ``env_id`` (e.g. ``randomize=True``) updated with ``extra``."""
    return {**gym.spec(env_id).kwargs, **(extra or {})}


# ----------------------------------------------------------------------------- configuration
@dataclass
class TrainConfig:
    """Everything a training run needs; ``train.py``'s flags map one-to-one onto it."""

    algo: str = "ppo"
    env_id: str = "SlewCrane-v1"
    n_timesteps: int | None = None  # None: from the hyperparameter file
    seed: int = 0
    n_envs: int | None = None  # None: from the hyperparameter file
    vec_env: str = "native"
    eval_freq: int = 100_000  # env steps
    eval_episodes: int | None = None  # None: default_eval_episodes (1; a randomised env's: 8 plants)
    eval_horizon: float | None = None  # None: the task's horizon (40 s; the move's: its longest case's)
    save_freq: int = 1_000_000  # env steps
    out: Path | None = None
    resume: Path | None = None
    device: str = "cpu"
    progress_bar: bool = False
    # plain progress lines (every 10 % of the steps, at least this many s apart; agents.rl.callbacks'
    # progress_line), for an output that is not a terminal; None: none
    progress_log: float | None = None
    tensorboard: Path | None = None
    hyperparams: dict[str, Any] = field(default_factory=dict)
    torch_threads: int = 1
    final_evaluation: bool = True
    verbose: int = 0
    overwrite: bool = False  # a new run may replace the run in its folder (agents.runs.own_run_dir)

    def run_dir(self) -> Path:
        """``out``; else the resumed run's folder; else ``runs/<algo>_<env>_<seed>``."""
        if self.out:
            return Path(self.out)
        if self.resume:
            ckpt = Path(self.resume)
            if ckpt.is_dir():
                return ckpt
            return ckpt.parent.parent if ckpt.parent.name == "checkpoints" else ckpt.parent
        return Path("runs") / f"{self.algo}_{self.env_id}_{self.seed}"


def _to_yaml(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _to_yaml(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_to_yaml(v) for v in obj]
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


def frame_stack_of(hp: dict[str, Any]) -> int:
    """The ``frame_stack`` hyperparameter (RL Zoo's: the policy sees the last ``k`` observations,
    SB3's ``VecFrameStack``), 1 when absent; ``ValueError`` unless an integer in [1, 64]."""
    k = hp.get("frame_stack", 1)
    if k is None:
        return 1
    if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 64:
        raise ValueError(f"frame_stack must be an integer in [1, 64], got {k!r}")
    return k


def sensing_kwargs(env_id: str, env_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """The sensing arguments (``sensors``, ``informed``) of ``env_id`` with ``env_kwargs``: what an
    evaluation of its policy on a given plant passes to the nominal env of the task (the policy
    sees the observations it was trained on)."""
    kwargs = env_kwargs_of(env_id, env_kwargs)
    return {k: kwargs[k] for k in SENSING_ARGS if k in kwargs}


def default_eval_episodes(env_id: str) -> int:
    """Plants per evaluation when not given: 1 for a nominal env, :data:`RANDOM_EVAL_PLANTS` for a
    randomised one."""
    return RANDOM_EVAL_PLANTS if env_kwargs_of(env_id).get("randomize") else 1


def eval_cases(
    env_id: str, episodes: int, seed: int, env_kwargs: dict[str, Any] | None = None
) -> list[EvalCase]:
    """The evaluation episodes: every plant of :func:`eval_plants`, for the move at each of
    :data:`EVAL_ANGLES` (at the training env's own ``target_angle`` when ``env_kwargs`` fix one)."""
    from agents.evaluation import env_task

    fixed = (env_kwargs or {}).get("target_angle")
    angles = (None,) if not env_task(env_id).target_position else EVAL_ANGLES if fixed is None else (fixed,)
    return [EvalCase(p, a) for p in eval_plants(env_id, episodes, seed) for a in angles]


def eval_horizon(cfg: TrainConfig, cases: list[EvalCase]) -> float:
    """``cfg.eval_horizon``, or the task's horizon of the longest case."""
    from agents.evaluation import env_task

    if cfg.eval_horizon is not None:
        return float(cfg.eval_horizon)
    task = env_task(cfg.env_id)
    return max(task.horizon(c.plant, c.plant.omega_star, c.theta) for c in cases)


def eval_plants(env_id: str, episodes: int, seed: int) -> list:
    """Plants (CraneParams) the evaluation runs on: the nominal one, or draws for the random env."""
    from crane_env import CraneParams

    kwargs = env_kwargs_of(env_id)
    nominal = kwargs.get("params") or CraneParams()
    if not kwargs.get("randomize"):
        return [nominal]
    env = gym.make(env_id)
    plants = []
    for k in range(max(1, episodes)):
        env.reset(seed=10_000 + seed * 100 + k)
        plants.append(env.unwrapped.params)
    env.close()
    return plants
