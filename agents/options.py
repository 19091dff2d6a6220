"""Mapping-valued hyperparameters (``demo_starts``, ``kickstart`` in agents/hyperparams/*.yml):
the one parser of their common form and of the teacher they name."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


def mapping_option(key: str, value: Any, defaults: dict[str, Any]) -> dict[str, Any] | None:
    """``value`` with ``defaults`` filled in: ``None``/``False`` is off (``None``), ``True`` the
    defaults, a mapping overrides them; ``teacher_kwargs`` (when a default) becomes a dict.

    Raises:
        ValueError: naming ``key``, for a value that is not a mapping, an unknown key or a
            ``teacher_kwargs`` that is not a mapping.
    """
    if value is None or value is False:
        return None
    if value is True:
        value = {}
    if not isinstance(value, dict):
        raise ValueError(f"{key} must be a mapping of {sorted(defaults)}, true or null, got {value!r}")
    unknown = sorted(set(value) - set(defaults))
    if unknown:
        raise ValueError(f"unknown {key} key(s) {unknown}; allowed: {sorted(defaults)}")
    cfg = {**defaults, **value}
    if "teacher_kwargs" in defaults:
        kwargs = cfg["teacher_kwargs"]
        if kwargs is not None and not isinstance(kwargs, dict):
            raise ValueError(f"{key}.teacher_kwargs must be a mapping, got {kwargs!r}")
        cfg["teacher_kwargs"] = dict(kwargs or {})
    return cfg


def check_teacher(key: str, name: Any, excluded: Iterable[str], also: Iterable[str] = (), what: str = "a baseline",
                  field: str = "teacher") -> str:  # fmt: skip
    """``name`` if it names a baseline (agents.baselines, extra ones included) not in ``excluded``,
    or one of ``also``; else ``ValueError`` saying ``{key}.{field} must be {what}``."""
    from agents.baselines import ALL_BASELINES

    if name in set(also) or (name in ALL_BASELINES and name not in set(excluded)):
        return str(name)
    raise ValueError(f"{key}.{field} must be {what}, got {name!r}")
