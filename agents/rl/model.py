"""The model of a run: its constructor's arguments, its initialisation, saving and resuming.

==================================  ==========================================================
:func:`init_hold_load`              the fresh policy's action holds the load (``hold_load_init``)
:func:`save_model`                  ``X.zip`` with its VecNormalize statistics and replay buffer
:func:`_checkpoint_of`              the checkpoint ``--resume`` names (a zip or a run folder)
==================================  ==========================================================
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from agents.policy import VECNORM_SUFFIX
from agents.rl.config import SPECIAL_KEYS, env_kwargs_of
from agents.validation import SCHEDULED, callback_schedules, schedule

#: Suffix of the replay buffer saved beside a checkpoint (statistics: agents.policy.VECNORM_SUFFIX).
REPLAY_SUFFIX = "_replay_buffer.pkl"


def _activation(name: str):
    import torch.nn as nn

    table = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU, "leaky_relu": nn.LeakyReLU, "silu": nn.SiLU}
    if name not in table:
        raise ValueError(f"policy_kwargs.activation_fn must be one of {sorted(table)}, got {name!r}")
    return table[name]


def _algo_kwargs(algo: str, hp: dict[str, Any], n_actions: int) -> dict[str, Any]:
    kwargs = {k: v for k, v in hp.items() if k not in SPECIAL_KEYS}
    for key in SCHEDULED:
        if key in kwargs:
            kwargs[key] = schedule(key, kwargs[key])
    for key, value in callback_schedules(kwargs).items():  # (the start; agents.rl.callbacks.entropy_schedule)
        kwargs[key] = float(schedule(key, value)(1.0))
    pk = dict(kwargs.get("policy_kwargs") or {})
    if isinstance(pk.get("activation_fn"), str):
        pk["activation_fn"] = _activation(pk["activation_fn"])
    if pk:
        kwargs["policy_kwargs"] = pk
    if hp.get("noise_type"):
        from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

        noises = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
        cls = noises[hp["noise_type"]]
        std = float(hp.get("noise_std", 0.1))
        kwargs["action_noise"] = cls(mean=np.zeros(n_actions), sigma=std * np.ones(n_actions))
    return kwargs


def hold_load_action(env_id: str, env_kwargs: dict | None = None) -> float:
    """The normalised action that holds the load, ``M0 / M_max`` at the env's nominal parameters."""
    from crane_env import CraneParams

    p = env_kwargs_of(env_id, env_kwargs).get("params") or CraneParams()
    return p.M0 / p.M_max


def init_hold_load(model, action: float) -> None:
    """Bias the fresh policy so that its (deterministic) action holds the load (spec §6).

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
            linear = [m for m in mu.modules() if isinstance(m, th.nn.Linear)]
            last = mu if isinstance(mu, th.nn.Linear) else linear[-1]
            last.bias.fill_(math.atanh(action))
            if hasattr(pol, "actor_target"):
                pol.actor_target.load_state_dict(pol.actor.state_dict())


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
            raise ValueError(
                f"--resume {ckpt}: its VecNormalize statistics ({ckpt.stem}{VECNORM_SUFFIX}) "
                "are missing, and this run normalises observations; resume from a checkpoint "
                "that has them"
            )
        return venv
    try:
        venv = VecNormalize.load(str(stats), venv)
    except Exception as exc:  # noqa: BLE001 - a corrupted or foreign pickle raises anything
        reason = f"{type(exc).__name__}: {exc}"
        raise ValueError(f"{stats}: cannot use these VecNormalize statistics ({reason})") from None
    venv.training = True
    return venv
