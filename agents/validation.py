"""Validation of a run's hyperparameters before anything is created (:func:`check_hyperparams`).

Every key must be one the algorithm's constructor takes or one :mod:`agents.rl` handles
(``SPECIAL_KEYS``); a value must have the type of the constructor's default (an integral float is
taken as an int) and lie in the range that makes sense (:data:`RANGES`: ``gamma`` in ``(0, 1]``...).
Errors are ``ValueError`` naming the key, so that ``train.py`` reports them in one line.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from typing import Any

from agents.demo_starts import demo_config
from agents.kickstart import kick_config

#: ``key: (low, high, low_open, high_open)`` for numeric hyperparameters (``None``: unbounded).
RANGES: dict[str, tuple[float | None, float | None, bool, bool]] = {
    "gamma": (0.0, 1.0, True, False),
    "gae_lambda": (0.0, 1.0, False, False),
    "tau": (0.0, 1.0, True, False),
    "learning_rate": (0.0, None, True, False),
    "ent_coef": (0.0, None, False, False),
    "vf_coef": (0.0, None, False, False),
    "max_grad_norm": (0.0, None, True, False),
    "clip_range": (0.0, None, True, False),
    "target_kl": (0.0, None, True, False),
    "n_steps": (1, None, False, False),
    "batch_size": (1, None, False, False),
    "n_epochs": (1, None, False, False),
    "buffer_size": (1, None, False, False),
    "learning_starts": (0, None, False, False),
    "policy_delay": (1, None, False, False),
    "target_policy_noise": (0.0, None, False, False),
    "target_noise_clip": (0.0, None, False, False),
    "noise_std": (0.0, None, False, False),
    "n_envs": (1, None, False, False),
    "n_timesteps": (1, None, False, False),
}
#: Constructor arguments that train.py sets from its flags (not hyperparameters).
FROM_FLAGS = {
    "seed": "--seed",
    "device": "--device",
    "verbose": "-v",
    "tensorboard_log": "--tensorboard",
    "env": "--env",
    "_init_setup_model": None,
}
#: ``normalize``'s keys (VecNormalize's arguments; ``gamma`` comes from the hyperparameters).
NORMALIZE_KEYS = ("norm_obs", "norm_reward", "clip_obs", "clip_reward", "epsilon", "norm_obs_keys")
NOISE_TYPES = (None, "normal", "ornstein-uhlenbeck")
#: The smallest learning rate taken (below it nothing is learnt; 5e-324 is a subnormal float).
MIN_LEARNING_RATE = 1e-12


def _non_finite(value: Any, key: str) -> None:
    """Refuse a NaN or infinite number anywhere in ``value`` (nested mappings and lists too)."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"hyperparameter {key} must be a finite number, got {value!r}")
    if isinstance(value, Mapping):
        for k, v in value.items():
            _non_finite(v, f"{key}.{k}")
    elif isinstance(value, (list, tuple)):
        for v in value:
            _non_finite(v, key)


def _check_net_arch(key: str, arch: Any) -> None:
    """``net_arch`` (a list of widths, or a mapping of such lists: ``pi``, ``vf``, ``qf``): widths >= 1."""
    lists = arch.values() if isinstance(arch, Mapping) else [arch]
    for widths in lists:
        if widths is None:
            continue
        if not isinstance(widths, (list, tuple)):
            raise ValueError(f"hyperparameter {key} must be a list of layer widths, got {arch!r}")
        for w in widths:
            if isinstance(w, float) and w.is_integer():
                w = int(w)
            if isinstance(w, bool) or not isinstance(w, int) or w < 1:
                raise ValueError(f"hyperparameter {key}: layer widths must be integers >= 1, got {arch!r}")


def check_env_kwargs(env_kwargs: Mapping[str, Any] | None) -> None:
    """Refuse an ``env_kwargs`` key that no SlewCrane env takes (its constructor's arguments and
    the tasks' arguments, :data:`agents.rl.config.TASK_ARGS`), naming it."""
    from agents.rl.config import TASK_ARGS
    from crane_env import SlewCraneEnv

    if not env_kwargs:
        return
    params = inspect.signature(SlewCraneEnv.__init__).parameters
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    known = {k for k, p in params.items() if k != "self" and p.kind in kinds} | set(TASK_ARGS)
    unknown = sorted(str(k) for k in env_kwargs if k not in known)
    if unknown:
        raise ValueError(
            f"unknown env argument(s) {', '.join(f'env_kwargs.{k}' for k in unknown)}; "
            f"known: {', '.join(sorted(known))}"
        )


def check_batch_size(hp: Mapping[str, Any], n_envs: int) -> None:
    """Refuse a ``batch_size`` larger than an on-policy rollout (``n_steps * n_envs``)."""
    n_steps, batch = hp.get("n_steps"), hp.get("batch_size")
    if not isinstance(n_steps, int) or not isinstance(batch, int):
        return
    rollout = n_steps * int(n_envs)
    if batch > rollout:
        raise ValueError(
            f"hyperparameter batch_size {batch} is larger than a rollout (n_steps x n_envs = "
            f"{n_steps} x {n_envs} = {rollout}); lower batch_size or raise n_steps or n_envs"
        )


#: The hyperparameters that may be a schedule (:func:`schedule`): ``lin_<value>`` (RL Zoo's format:
#: ``value`` times the progress remaining, from ``value`` at the start to 0 at the end) or
#: ``step_<value>_<fraction>`` (``value`` for the first ``fraction`` of the run's steps, 0 after):
#: SB3 takes these as callables.
SCHEDULED = ("learning_rate", "clip_range")
#: The schedules' names (the part before the first ``_``).
SCHEDULES = ("lin", "step")
#: The same for an on-policy algorithm's entropy coefficient (a float in SB3, set before each update
#: by :func:`agents.rl.callbacks.entropy_schedule`; SAC's own ``auto`` strings are not schedules).
CALLBACK_SCHEDULED = ("ent_coef",)


def _is_schedule(value: Any) -> bool:
    return isinstance(value, str) and value.partition("_")[0] in SCHEDULES


def callback_schedules(hp: Mapping[str, Any]) -> dict[str, str]:
    """The keys of :data:`CALLBACK_SCHEDULED` that ``hp`` sets to a schedule (:func:`schedule`), with it."""
    return {k: hp[k] for k in CALLBACK_SCHEDULED if _is_schedule(hp.get(k))}


class StepSchedule:
    """``value`` for the first ``fraction`` of the run, 0 after: SB3's schedule of the progress
    remaining (1 at the start, 0 at the end), as ``step_<value>_<fraction>`` names it."""

    def __init__(self, value: float, fraction: float):
        self.value, self.fraction = float(value), float(fraction)

    def __call__(self, progress_remaining: float) -> float:
        return self.value if self.fraction >= 1.0 or 1.0 - float(progress_remaining) < self.fraction else 0.0

    def __repr__(self) -> str:
        return f"StepSchedule(value={self.value}, fraction={self.fraction})"


def _numbers(text: str, count: int) -> list[float]:
    parts = text.split("_")
    try:
        numbers = [float(x) for x in parts] if len(parts) == count else []
    except ValueError:
        numbers = []
    return numbers if all(math.isfinite(x) for x in numbers) else []


def schedule(key: str, value: Any) -> Any:
    """``value``, or the schedule it names, for SB3: ``lin_<c>`` (RL Zoo's linear schedule, from ``c`` at
    the start to 0 at the end) or ``step_<c>_<f>`` (``c`` for the first fraction ``f`` of the run's
    steps, 0 after: a learner's exploration bonus switched off for the run's end, docs/experiments.md).

    Raises:
        ValueError: naming ``key``, if ``value`` is a string that is neither, or ``c`` is not positive,
            or ``f`` not in ``(0, 1]``.
    """
    if not isinstance(value, str):
        return value
    head, _, rest = value.partition("_")
    if head == "lin" and (numbers := _numbers(rest, 1)) and numbers[0] > 0:
        from stable_baselines3.common.utils import LinearSchedule

        return LinearSchedule(numbers[0], 0.0, 1.0)
    if head == "step" and (numbers := _numbers(rest, 2)) and numbers[0] > 0 and 0 < numbers[1] <= 1:
        return StepSchedule(*numbers)
    raise ValueError(
        f"{key}: expected a number, lin_<positive number> (RL Zoo's linear schedule) or "
        f"step_<positive number>_<fraction in (0, 1]> (the number for that fraction of the run, 0 after), "
        f"got {value!r}"
    )


def _constructor_defaults(algo_cls: type) -> dict[str, Any]:
    """The algorithm's constructor arguments and their defaults (``inspect.Parameter.empty`` if none)."""
    params = inspect.signature(algo_cls.__init__).parameters
    kinds = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
    return {k: p.default for k, p in params.items() if k not in ("self", "policy") and p.kind in kinds}


def _typed(key: str, value: Any, default: Any) -> Any:
    """``value`` checked against the type of ``default`` (bool, int, float; others unchecked; a schedule,
    :func:`schedule`'s ``lin_`` or ``step_``, where :data:`SCHEDULED` allows one)."""
    on_policy = key in CALLBACK_SCHEDULED and isinstance(default, float)
    if isinstance(value, str) and (key in SCHEDULED or on_policy):
        schedule(key, value)
        return value
    if key in CALLBACK_SCHEDULED and _is_schedule(value):
        raise ValueError(
            f"hyperparameter {key}: a schedule ({value!r}) is for the on-policy algorithms, whose {key} is a "
            f"number; this one's is {default!r} or a number"
        )
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise ValueError(f"hyperparameter {key} must be true or false, got {value!r}")
        return value
    if isinstance(default, int) and not isinstance(value, (list, tuple)):
        if isinstance(value, float) and math.isfinite(value) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise ValueError(f"hyperparameter {key} must be an integer, got {value!r}")
        return value
    if isinstance(default, float) and not callable(value):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ValueError(f"hyperparameter {key} must be a number, got {value!r}")
        return float(value)
    return value


def _in_range(key: str, value: Any) -> None:
    if key not in RANGES or isinstance(value, (str, list, tuple, dict)) or value is None or callable(value):
        return
    lo, hi, lo_open, hi_open = RANGES[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"hyperparameter {key} must be a finite number, got {value!r}")
    bad = (lo is not None and (value <= lo if lo_open else value < lo)) or (
        hi is not None and (value >= hi if hi_open else value > hi)
    )
    if bad:
        left = f"{'(' if lo_open else '['}{lo if lo is not None else '-inf'}"
        right = f"{hi if hi is not None else 'inf'}{')' if hi_open or hi is None else ']'}"
        interval = f"{left}, {right}"
        raise ValueError(f"hyperparameter {key} must be in {interval}, got {value!r}")


def check_hyperparams(
    algo: str, algo_cls: type, hp: Mapping[str, Any], special: tuple[str, ...]
) -> dict[str, Any]:
    """``hp`` checked for ``algo_cls`` (see the module docstring); returns it with integral floats as ints.

    ``special`` are the keys handled by :mod:`agents.rl` rather than the constructor.

    Raises:
        ValueError: naming the first bad key (unknown for the algorithm, wrong type, out of range).
    """
    defaults = _constructor_defaults(algo_cls)
    out = dict(hp)
    for key, value in hp.items():
        _non_finite(value, key)
        if key in FROM_FLAGS:
            flag = FROM_FLAGS[key]
            raise ValueError(
                f"hyperparameter {key} is not a hyperparameter" + (f": set it with {flag}" if flag else "")
            )
        if key not in defaults and key not in special:
            known = sorted(set(defaults) - set(FROM_FLAGS) | set(special))
            raise ValueError(f"unknown hyperparameter {key!r} for {algo}; known: {', '.join(known)}")
        if key in defaults and defaults[key] is not inspect.Parameter.empty:
            value = _typed(key, value, defaults[key])
        if key in ("n_envs", "n_timesteps"):
            value = _typed(key, value, 1)
        _in_range(key, value)
        if key == "learning_rate" and isinstance(value, float) and value < MIN_LEARNING_RATE:
            raise ValueError(f"hyperparameter learning_rate must be >= {MIN_LEARNING_RATE:g}, got {value!r}")
        out[key] = value
    normalize = out.get("normalize")
    if normalize not in (None, False) and not isinstance(normalize, Mapping):
        raise ValueError(
            f"hyperparameter normalize must be a mapping of {NORMALIZE_KEYS} or false, got {normalize!r}"
        )
    if isinstance(normalize, Mapping):
        unknown = sorted(set(normalize) - set(NORMALIZE_KEYS))
        if unknown:
            raise ValueError(f"unknown normalize key(s) {unknown}; allowed: {list(NORMALIZE_KEYS)}")
    if out.get("noise_type") not in NOISE_TYPES:
        raise ValueError(f"hyperparameter noise_type must be one of {NOISE_TYPES}, got {out['noise_type']!r}")
    for key in ("policy_kwargs", "env_kwargs"):
        if out.get(key) is not None and not isinstance(out[key], Mapping):
            raise ValueError(f"hyperparameter {key} must be a mapping, got {out[key]!r}")
    pk = out.get("policy_kwargs") or {}
    if pk.get("net_arch") is not None:
        _check_net_arch("policy_kwargs.net_arch", pk["net_arch"])
    check_env_kwargs(out.get("env_kwargs"))
    for key in ("hold_load_init", "horizon_terminal", "segment_terminal"):
        if key in out and not isinstance(out[key], bool):
            raise ValueError(f"hyperparameter {key} must be true or false, got {out[key]!r}")
    demo_config(out.get("demo_starts"))
    kick_config(out.get("kickstart"))
    return out


def check_device(device: str, flag: str = "--device") -> None:
    """Refuse a torch device that is not one or is not on this machine (``cuda`` without CUDA: SB3
    would train on the CPU without a word); ``auto`` and ``cpu`` are always fine."""
    if device in ("auto", "cpu"):
        return
    import torch

    try:
        kind = torch.device(device).type
    except (RuntimeError, TypeError, ValueError):
        raise ValueError(f"{flag} {device}: not a torch device (e.g. cpu, cuda, cuda:1, auto)") from None
    if kind == "cuda" and not torch.cuda.is_available():
        raise ValueError(f"{flag} {device}: CUDA is not available on this machine; use --device cpu")
    if kind == "mps" and not torch.backends.mps.is_available():
        raise ValueError(f"{flag} {device}: MPS is not available on this machine; use --device cpu")
