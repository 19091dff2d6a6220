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
``.train.lock``                     held while a run writes the folder (:mod:`agents.runs`)
==================================  ==========================================================
"""

from __future__ import annotations

import ast
import csv
import dataclasses
import math
import os
import shutil
import socket
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import yaml

from agents.demo_starts import demo_config, demo_library
from agents.kickstart import kick_config, kickstart
from agents.policy import VECNORM_SUFFIX
from agents.residual import RESIDUAL_CONFLICTS, ResidualBase, critic_warmup, residual_config, residual_vec_env, zero_action_head
from agents.validation import check_hyperparams
from crane_env.metrics import SPEED_TOL, beats

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
#: Hyperparameter keys handled here rather than passed to the algorithm's constructor.
SPECIAL_KEYS = ("n_envs", "n_timesteps", "policy", "normalize", "hold_load_init", "noise_type", "noise_std", "env_kwargs", "demo_starts", "kickstart",
                "frame_stack", "residual")
VEC_ENV_KINDS = ("native", "dummy", "subproc")
#: Suffix of the replay buffer saved beside a checkpoint (statistics: agents.policy.VECNORM_SUFFIX).
REPLAY_SUFFIX = "_replay_buffer.pkl"
#: The issue's quality bar: a start-up within this factor of the LP limit (SPEC §4) is on target;
#: the best-model selection counts the yardsticks beaten against the direct start only for those.
TARGET_OVER_LP = 1.5
#: The speed a model selected for a task with a speed limit may reach, over that limit (SPEC §8: 2 %).
SPEED_BAR = 1.0 + SPEED_TOL
#: The env arguments that set what a policy observes (crane_env.sensors), kept by its evaluations.
SENSING_ARGS = ("sensors", "informed")
#: Plants per evaluation of a randomised env (train.py's --eval-episodes default there).
RANDOM_EVAL_PLANTS = 8
#: Reset seed of the evaluations' first episode (the sensors' noise; evaluation plants have their own seeds).
EVAL_NOISE_SEED = 5000
#: The move's evaluation target angles [degrees] (SPEC §8: 15-180; the issue's bars at 30, 90, 180).
EVAL_ANGLES = (30.0, 90.0, 180.0)
#: Constructor arguments of a task's env that configure its task (the move's target angles).
TASK_ARGS = ("target_angle", "target_angle_range", "overspeed_trip")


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


def algorithms() -> dict[str, type]:
    """The trainable algorithms by name: SB3's and sb3-contrib's that suit a continuous action."""
    from sb3_contrib import TQC, TRPO
    from stable_baselines3 import A2C, PPO, SAC, TD3

    return {"ppo": PPO, "a2c": A2C, "sac": SAC, "td3": TD3, "tqc": TQC, "trpo": TRPO}


def _activation(name: str):
    import torch.nn as nn

    table = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU, "silu": nn.SiLU}
    if name not in table:
        raise ValueError(f"policy_kwargs.activation_fn must be one of {sorted(table)}, got {name!r}")
    return table[name]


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


def make_vec_env(
    env_id: str, n_envs: int, kind: str = "native", seed: int = 0, env_kwargs: dict | None = None, demo_starts: Any = None
):
    """An SB3 ``VecEnv`` of ``n_envs`` copies of ``env_id``, monitored (episode returns and lengths).

    ``native`` is the numpy-batched :class:`crane_env.vector_env.SlewCraneSB3VecEnv`; ``dummy`` and
    ``subproc`` wrap single ``gymnasium.make`` envs in SB3's DummyVecEnv / SubprocVecEnv.
    ``demo_starts`` (``{teacher, fraction}``, see :mod:`agents.demo_starts`) starts that share of
    the episodes part-way through the teacher's start-up (training envs only).
    """
    import crane_env  # noqa: F401  (registers the envs)
    from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecMonitor

    if kind not in VEC_ENV_KINDS:
        raise ValueError(f"vec_env must be one of {VEC_ENV_KINDS}, got {kind!r}")
    if int(n_envs) < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs!r}")
    demo = demo_config(demo_starts)
    if demo is not None:  # the envs' start_states (crane_env.env.SlewCraneEnv)
        states, plants = demo_library(env_id, env_kwargs, demo["teacher"], demo["teacher_kwargs"], demo["plants"])
        env_kwargs = {**(env_kwargs or {}), "start_states": states, "start_fraction": demo["fraction"]}
        if plants is not None:
            env_kwargs["start_plants"] = plants
    kwargs = env_kwargs_of(env_id, env_kwargs)
    if kind == "native":
        from crane_env.vector_env import SlewCraneSB3VecEnv

        kwargs["task"] = task_of(env_id, kwargs)
        return VecMonitor(SlewCraneSB3VecEnv(int(n_envs), seed=seed, **kwargs))
    cls = DummyVecEnv if kind == "dummy" else SubprocVecEnv
    # "crane_env:<id>": gym.make imports crane_env (which registers the envs) in a subprocess worker too
    qualified = env_id if ":" in env_id else f"crane_env:{env_id}"
    return sb3_make_vec_env(qualified, n_envs=int(n_envs), seed=seed, vec_env_cls=cls, env_kwargs=env_kwargs)


# ----------------------------------------------------------------------------- model
def _algo_kwargs(algo: str, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    kwargs = {k: v for k, v in hp.items() if k not in SPECIAL_KEYS}
    pk = dict(kwargs.get("policy_kwargs") or {})
    if isinstance(pk.get("activation_fn"), str):
        pk["activation_fn"] = _activation(pk["activation_fn"])
    if pk:
        kwargs["policy_kwargs"] = pk
    if hp.get("noise_type"):
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        cls = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}[hp["noise_type"]]
        std = float(hp.get("noise_std", 0.1))
        kwargs["action_noise"] = cls(mean=np.zeros(n_actions), sigma=std * np.ones(n_actions))
    return kwargs


def hold_load_action(env_id: str, env_kwargs: dict | None = None) -> float:
    """The normalised action that holds the load, ``M0 / M_max`` at the env's nominal parameters."""
    from crane_env import CraneParams

    p = env_kwargs_of(env_id, env_kwargs).get("params") or CraneParams()
    return p.M0 / p.M_max


def init_hold_load(model, action: float) -> None:
    """Bias the fresh policy so that its (deterministic) action holds the load (SPEC §6).

    The policy then starts from a safe, motionless behaviour instead of a random torque.
    On-policy Gaussian policies: the mean's bias; squashed actors (SAC, TQC): the bias of
    the pre-tanh mean; TD3: the actor's last layer before its tanh (and its target).
    """
    import torch as th

    pol = model.policy
    with th.no_grad():
        if hasattr(pol, "action_net"):  # PPO, A2C, TRPO
            pol.action_net.bias.fill_(action)
        elif hasattr(pol, "actor") and hasattr(pol.actor, "mu"):
            mu = pol.actor.mu
            last = mu if isinstance(mu, th.nn.Linear) else [m for m in mu.modules() if isinstance(m, th.nn.Linear)][-1]
            last.bias.fill_(math.atanh(action))
            if hasattr(pol, "actor_target"):
                pol.actor_target.load_state_dict(pol.actor.state_dict())


# ----------------------------------------------------------------------------- saving
def save_model(model, stem: Path, replay_buffer: bool = False) -> Path:
    """Save ``stem.zip`` with its VecNormalize statistics (and optionally the replay buffer) beside it."""
    from stable_baselines3.common.vec_env import VecNormalize

    stem.parent.mkdir(parents=True, exist_ok=True)
    model.save(stem.with_suffix(".zip"))
    venv = model.get_vec_normalize_env()
    if isinstance(venv, VecNormalize):
        venv.save(str(stem) + VECNORM_SUFFIX)
    if replay_buffer and getattr(model, "replay_buffer", None) is not None:
        model.save_replay_buffer(str(stem) + REPLAY_SUFFIX)
    return stem.with_suffix(".zip")


def _callbacks():
    from stable_baselines3.common.callbacks import BaseCallback, EvalCallback

    class CheckpointSaver(BaseCallback):
        """Every ``save_freq`` env steps save ``checkpoints/ckpt_<N>`` (model, statistics, replay buffer)."""

        def __init__(self, folder: Path, save_freq: int):
            super().__init__()
            self.folder, self.save_freq, self._last = folder, int(save_freq), 0

        def _on_training_start(self) -> None:
            self._last = self.num_timesteps

        def _on_step(self) -> bool:
            if self.save_freq > 0 and self.num_timesteps - self._last >= self.save_freq:
                self._last = self.num_timesteps
                save_model(self.model, self.folder / f"ckpt_{self.num_timesteps}", replay_buffer=True)
            return True

    class YardstickEvalCallback(EvalCallback):
        """EvalCallback that also measures the SPEC §4 yardsticks and keeps the best by them.

        Every ``eval_freq`` env steps: SB3's evaluation of the mean episode reward (logged,
        ``evaluations.npz``), then the deterministic policy's start-up over ``horizon`` s on
        each evaluation plant, judged against that plant's direct start and LP limit. The best
        model is the one with, in this order of precedence:

        1. the most usable starts (``usable_fraction``);
        2. the most starts within :data:`TARGET_OVER_LP` times the LP limit (``within_target``) and,
           for a task with a speed limit (the move), never above it by more than the band's 2 %
           (SPEC §8; a faster move that breaks the limit is not on target);
        3. the most yardsticks beaten against the direct start, counted on those starts only
           (``beats_direct``, mean over plants; a start outside the target counts 0, so a slow
           but gentle start never outranks a fast one);
        4. the smallest mean ``time_to_usable``; 5. the highest mean reward.

        It is saved as ``best_model.zip`` with its statistics. A ``resumed`` run starts from the
        best score in its folder's ``eval_yardsticks.csv``; a new run from none.
        """

        def __init__(self, eval_env, run_dir: Path, cases: list, horizon: float, trial=None, resumed: bool = False,
                     env_id: str = "SlewCrane-v0", sensing: dict[str, Any] | None = None, residual=None, **kwargs):  # fmt: skip
            super().__init__(eval_env, best_model_save_path=None, log_path=str(run_dir), **kwargs)
            self.run_dir, self.cases, self.horizon, self.trial = run_dir, cases, horizon, trial
            from agents.evaluation import env_task

            self.task = env_task(env_id)
            self.env_id = self.task.env_id  # (the plants of the cases are given: the nominal env's id)
            self.sensing = dict(sensing or {})  # the training env's sensors and plant measurement (sensing_kwargs)
            self.resumed = resumed
            self.residual = residual  # (a residual policy's base: agents.residual.ResidualBase)
            self.best_score: tuple = (-math.inf,)
            self.best_summary: dict[str, Any] = {}
            self._csv = run_dir / "eval_yardsticks.csv"
            self.references: list[tuple[dict[str, Any], float]] = []

        def _init_callback(self) -> None:
            super()._init_callback()
            from agents.baselines import lp_limit, make_baseline
            from agents.evaluation import evaluate_controller

            if self.resumed and (self.run_dir / "best_model.zip").exists():  # the best so far is the bar to beat
                self.best_score = max(self.best_score, best_logged_score(self._csv))
            # per case: the direct baseline's yardsticks and the time_to_usable target
            self.references = [
                (evaluate_controller(make_baseline("direct", c.plant, task=self.task, theta=c.theta), c.plant,
                                     horizon=self.horizon, env_id=self.env_id, options=c.options)[1],
                 TARGET_OVER_LP * lp_limit(c.plant, task=self.task, theta=c.theta)[0])
                for c in self.cases
            ]  # fmt: skip

        def _on_step(self) -> bool:
            eval_now = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            keep_going = super()._on_step()
            if eval_now:
                summary = self.yardstick_summary()
                score = selection_score(summary)
                for k, v in summary.items():
                    self.logger.record(f"eval/{k}", v)
                self._append_csv(summary)
                if score > self.best_score:
                    self.best_score, self.best_summary = score, summary
                    save_model(self.model, self.run_dir / "best_model")
                if self.trial is not None:
                    import optuna

                    self.trial.report(trial_objective(summary), step=self.num_timesteps)
                    if self.trial.should_prune():
                        raise optuna.TrialPruned()
            return keep_going

        def yardstick_summary(self) -> dict[str, float]:
            from agents.evaluation import evaluate_controller
            from agents.policy import SB3Policy

            policy = SB3Policy(self.model, self.model.get_vec_normalize_env(), residual=self.residual)
            ttu, reached, on_target, beaten, resid = [], [], [], [], []
            for k, (c, (direct, target)) in enumerate(zip(self.cases, self.references)):
                _, m = evaluate_controller(policy, c.plant, horizon=self.horizon, env_id=self.env_id, options=c.options,
                                           seed=EVAL_NOISE_SEED + k, **self.sensing)  # fmt: skip
                t = m["time_to_usable"]
                reached.append(t is not None)
                ttu.append(t if t is not None else self.horizon)
                on_target.append(on_target_case(m, target, self.task, c.plant.omega_star))
                beaten.append(sum(beats(m, direct, self.task).values()) if on_target[-1] else 0)
                resid.append(max(m["residual_d_g"], m["residual_d_p"]))
            return {
                "timesteps": float(self.num_timesteps),
                "usable_fraction": float(np.mean(reached)),
                "within_target": float(np.mean(on_target)),
                "beats_direct": float(np.mean(beaten)),
                "time_to_usable": float(np.mean(ttu)),
                "residual_offset": float(np.mean(resid)),
                "mean_reward": float(self.last_mean_reward),
            }

        def _append_csv(self, row: dict[str, float]) -> None:
            new = not self._csv.exists()
            with self._csv.open("a", newline="") as fh:
                w = csv.DictWriter(fh, fieldnames=list(row))
                if new:
                    w.writeheader()
                w.writerow(row)

    return CheckpointSaver, YardstickEvalCallback


def on_target_case(yardsticks: dict[str, Any], target: float, task, omega: float) -> bool:
    """Whether one evaluation case is on target for the best-model selection: usable within
    ``target`` seconds and, for a task with a speed limit, never faster than :data:`SPEED_BAR` times it."""
    t = yardsticks["time_to_usable"]
    keeps = task.speed_limit is None or yardsticks["peak_speed"] <= SPEED_BAR * task.speed_limit * omega
    return t is not None and t <= target and keeps


def selection_score(summary: dict[str, float]) -> tuple[float, ...]:
    """The best-model order of :class:`YardstickEvalCallback` (higher is better), from its summary."""
    return (summary["usable_fraction"], summary["within_target"], summary["beats_direct"],
            -summary["time_to_usable"], summary["mean_reward"])


def best_logged_score(path: Path) -> tuple[float, ...]:
    """The best :func:`selection_score` among the evaluations logged in ``eval_yardsticks.csv``
    (``(-inf,)`` without any; rows of an older format, without the score's columns, are skipped)."""
    best: tuple[float, ...] = (-math.inf,)
    if path.exists():
        with path.open(newline="") as fh:
            for row in csv.DictReader(fh):
                try:
                    best = max(best, selection_score({k: float(v) for k, v in row.items()}))
                except (KeyError, TypeError, ValueError):
                    continue
    return best


def trial_objective(summary: dict[str, float]) -> float:
    """Optuna's objective (to minimise): mean time_to_usable, a not-usable start counting as ``horizon``."""
    return float(summary["time_to_usable"])


# ----------------------------------------------------------------------------- configuration
@dataclass
class TrainConfig:
    """Everything a training run needs; ``train.py``'s flags map one-to-one onto it."""

    algo: str = "ppo"
    env_id: str = "SlewCrane-v0"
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
    """Plants per evaluation when not given: 1 for a nominal env, :data:`RANDOM_EVAL_PLANTS` for a randomised one."""
    return RANDOM_EVAL_PLANTS if env_kwargs_of(env_id).get("randomize") else 1


def eval_cases(env_id: str, episodes: int, seed: int) -> list[EvalCase]:
    """The evaluation episodes: every plant of :func:`eval_plants`, for the move at each of
    :data:`EVAL_ANGLES`."""
    from agents.evaluation import env_task

    angles = EVAL_ANGLES if env_task(env_id).target_position else (None,)
    return [EvalCase(p, a) for p in eval_plants(env_id, episodes, seed) for a in angles]


def eval_horizon(cfg: "TrainConfig", cases: list[EvalCase]) -> float:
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


def resolve(cfg: TrainConfig) -> tuple[dict[str, Any], int, int]:
    """Hyperparameters, total timesteps and number of envs of a configuration."""
    hp = check_hyperparams(cfg.algo, algorithms()[cfg.algo], load_hyperparams(cfg.algo, cfg.env_id, cfg.hyperparams),
                           SPECIAL_KEYS)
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
    return hp, n_timesteps, n_envs


def _checkpoint_of(path: Path) -> Path:
    """A checkpoint zip from ``--resume PATH`` (a zip, or a run folder: its latest checkpoint)."""
    path = Path(path)
    if path.is_dir():
        ckpts = sorted((path / "checkpoints").glob("ckpt_*.zip"), key=lambda p: int(p.stem.split("_")[1]))
        if not ckpts:
            raise ValueError(f"--resume {path}: no checkpoints/ckpt_*.zip in that run folder")
        return ckpts[-1]
    if not path.is_file():
        raise ValueError(f"--resume {path}: no such file")
    return path


def _resumed_env(ckpt: Path, stats: Path | None, venv, normalize: bool):
    """The training env of a resumed run: ``venv`` wrapped in the checkpoint's VecNormalize statistics.

    Raises:
        ValueError: if the run normalises and the statistics are missing, or they are unreadable
            or do not fit ``venv``.
    """
    from stable_baselines3.common.vec_env import VecNormalize

    if stats is None:
        if normalize:
            raise ValueError(f"--resume {ckpt}: its VecNormalize statistics ({ckpt.stem}{VECNORM_SUFFIX}) are missing, "
                             "and this run normalises observations; resume from a checkpoint that has them")
        return venv
    try:
        venv = VecNormalize.load(str(stats), venv)
    except Exception as exc:  # noqa: BLE001 - a corrupted or foreign pickle raises anything
        raise ValueError(f"{stats}: cannot use these VecNormalize statistics ({type(exc).__name__}: {exc})") from None
    venv.training = True
    return venv


def build(cfg: TrainConfig, trial=None):
    """Environment, model and callbacks of a run (new, or resumed from ``cfg.resume``)."""
    import torch
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize, unwrap_vec_normalize

    from agents.policy import load_model

    torch.set_num_threads(max(1, int(cfg.torch_threads)))
    hp, n_timesteps, n_envs = resolve(cfg)
    run_dir = cfg.run_dir()
    run_dir.mkdir(parents=True, exist_ok=True)
    env_kwargs = hp.get("env_kwargs") or {}
    venv = make_vec_env(cfg.env_id, n_envs, cfg.vec_env, cfg.seed, env_kwargs, hp.get("demo_starts"))
    residual = residual_config(hp.get("residual"))
    if residual is not None:  # (under VecNormalize and the frame stack: they see the base's action too)
        venv = residual_vec_env(venv, ResidualBase(cfg.env_id, env_kwargs, **residual))
    normalize = hp.get("normalize") or {}
    kick = kick_config(hp.get("kickstart"))
    n_stack = frame_stack_of(hp)
    if n_stack > 1 and kick is not None:
        raise ValueError("frame_stack and kickstart cannot be combined (the imitation fits single observations)")
    if cfg.resume:
        ckpt = _checkpoint_of(cfg.resume)
        model, stats = load_model(ckpt, algo=cfg.algo, env=None, device=cfg.device)
        venv = _resumed_env(ckpt, stats, venv, bool(normalize))
        if n_stack > 1:
            venv = VecFrameStack(venv, n_stack)
        try:
            model.set_env(venv)
        except ValueError as exc:
            raise ValueError(f"--resume {ckpt}: does not fit this run's env ({' '.join(str(exc).split())})") from None
        replay = Path(str(ckpt.with_suffix("")) + REPLAY_SUFFIX)
        if replay.exists() and hasattr(model, "load_replay_buffer"):
            try:
                model.load_replay_buffer(replay)
            except Exception as exc:  # noqa: BLE001 - a corrupted pickle raises anything
                raise ValueError(f"{replay}: cannot read the replay buffer ({type(exc).__name__}: {exc})") from None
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
        except (TypeError, ValueError, AssertionError, RuntimeError) as exc:  # e.g. an unknown policy_kwargs key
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
    eval_base = None if residual is None else ResidualBase(cfg.env_id, env_kwargs, **residual)
    if eval_base is not None:
        eval_env = residual_vec_env(eval_env, eval_base)
    if unwrap_vec_normalize(venv) is not None:  # (under the frame stack, if any)
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False, **{k: v for k, v in normalize.items() if k != "norm_reward"})
    if n_stack > 1:
        eval_env = VecFrameStack(eval_env, n_stack)
    eval_episodes = cfg.eval_episodes or default_eval_episodes(cfg.env_id)
    cases = eval_cases(cfg.env_id, eval_episodes, cfg.seed)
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
            residual=eval_base,  # (the same base as the eval env's: each evaluation restarts it at every episode)
            eval_freq=max(1, cfg.eval_freq // n_envs) if cfg.eval_freq > 0 else 0,  # 0: never
            n_eval_episodes=eval_episodes,
            deterministic=True,
            verbose=0,
        ),
    ]
    if residual is not None and residual["warmup"]:
        callbacks.append(critic_warmup(residual["warmup"]))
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
    from agents.cli import writable_dir
    from agents.runs import own_run_dir

    resolve(cfg)  # every hyperparameter checked before anything is created
    run_dir = cfg.run_dir()
    if cfg.tensorboard:
        writable_dir(cfg.tensorboard, "--tensorboard")
    created = not run_dir.exists()
    writable_dir(run_dir, "--out")
    try:
        with own_run_dir(run_dir, resume=cfg.resume is not None, overwrite=cfg.overwrite):
            return _train_in(cfg, trial)
    except BaseException:
        if created and not (run_dir / "config.yml").exists():  # no run folder left behind by a failed start
            shutil.rmtree(run_dir, ignore_errors=True)
        raise


def _train_in(cfg: TrainConfig, trial=None) -> dict[str, Any]:
    """:func:`train` in its (owned) run folder."""
    model, callbacks, n_timesteps, run_dir = build(cfg, trial)
    remaining = n_timesteps - model.num_timesteps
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
        print(f"\ninterrupted at {model.num_timesteps} steps; saved {path}\n"
              f"resume with: python train.py --resume {run_dir}", file=sys.stderr)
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


def final_evaluation(run_dir: Path, cfg: TrainConfig) -> dict[str, dict]:
    """The run's best model against every baseline of its task (metrics.json, metrics.md, plots in
    ``run_dir``; the move at 90 degrees)."""
    from agents.baselines import make_baselines
    from agents.evaluation import env_task, run_evaluation
    from agents.policy import load_policy

    task = env_task(cfg.env_id)
    case = EvalCase(eval_plants(cfg.env_id, 1, cfg.seed)[0], 90.0 if task.target_position else None)
    hp = load_hyperparams(cfg.algo, cfg.env_id, cfg.hyperparams)
    sensing = sensing_kwargs(cfg.env_id, hp.get("env_kwargs"))
    # the baselines know the sensors they see (the full-state ones filter non-ideal readings)
    controllers = dict(make_baselines(case.plant, task=task, theta=case.theta, sensors=sensing.get("sensors")))
    controllers["policy"] = load_policy(run_dir / "best_model.zip")
    return run_evaluation(controllers, case.plant, run_dir, horizon=eval_horizon(cfg, [case]), env_id=task.env_id,
                          options=case.options, seed=EVAL_NOISE_SEED, **sensing)  # fmt: skip


# ----------------------------------------------------------------------------- tuning
def sample_hyperparams(trial, algo: str) -> dict[str, Any]:
    """Optuna search space (RL Zoo's style), as overrides of the YAML hyperparameters."""
    hp: dict[str, Any] = {
        "learning_rate": trial.suggest_float("learning_rate", 5e-5, 2e-3, log=True),
        "gamma": trial.suggest_categorical("gamma", [0.99, 0.995, 0.998]),
    }
    width = trial.suggest_categorical("net_width", [64, 128, 256])
    if algo in ("ppo", "a2c", "trpo"):
        hp["n_steps"] = trial.suggest_categorical("n_steps", [64, 128, 256, 512])
        hp["gae_lambda"] = trial.suggest_categorical("gae_lambda", [0.9, 0.95, 0.98])
        hp["policy_kwargs"] = {
            "net_arch": {"pi": [width, width], "vf": [width, width]},
            "log_std_init": trial.suggest_float("log_std_init", -2.5, 0.0),
        }
        if algo in ("ppo", "trpo"):
            hp["batch_size"] = trial.suggest_categorical("batch_size", [256, 512, 1024, 2048])
        if algo == "ppo":
            hp["clip_range"] = trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3])
            hp["n_epochs"] = trial.suggest_categorical("n_epochs", [5, 10, 20])
            hp["ent_coef"] = trial.suggest_float("ent_coef", 1e-8, 1e-2, log=True)
    else:
        hp["batch_size"] = trial.suggest_categorical("batch_size", [128, 256, 512])
        hp["tau"] = trial.suggest_categorical("tau", [0.005, 0.01, 0.02])
        hp["policy_kwargs"] = {"net_arch": [width, width]}
    return hp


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
    except Exception as exc:  # noqa: BLE001 - SQLAlchemy: ArgumentError (malformed), OperationalError (unreachable)
        reason = " ".join(str(getattr(exc, "orig", None) or exc).split())[:300]
        raise ValueError(f"--storage {url}: cannot open the Optuna storage ({type(exc).__name__}: {reason})") from None


def optimize(cfg: TrainConfig, n_trials: int, storage: str | None = None, study_name: str | None = None,
             heartbeat: int = 60):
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
        raise ValueError("--optimize needs evaluations (--eval-freq > 0): a trial's score is its best evaluation")
    from agents.cli import writable_dir

    resolve(cfg)
    base = cfg.run_dir()
    shared = open_storage(storage, heartbeat) if storage else None  # (checked before any folder is made)
    writable_dir(base, "--out")
    storage = shared or open_storage(f"sqlite:///{(base / 'optuna.db').resolve()}", heartbeat)
    study = optuna.create_study(
        study_name=study_name or f"{cfg.algo}_{cfg.env_id}",
        storage=storage,
        load_if_exists=True,
        direction="minimize",
        sampler=optuna.samplers.TPESampler(seed=cfg.seed),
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
        hp, _, n_envs = resolve(tcfg)
        if "n_steps" in hp and hp.get("batch_size", 0) > hp["n_steps"] * n_envs:  # a minibatch fits one rollout
            tcfg.hyperparams["batch_size"] = hp["n_steps"] * n_envs
        summary = train(tcfg, trial=trial)
        return trial_objective(summary["best_eval"]) if summary["best_eval"] else eval_horizon(cfg, eval_cases(cfg.env_id, 1, cfg.seed))

    study.optimize(objective, n_trials=int(n_trials))
    return study
