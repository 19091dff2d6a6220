"""Mapping-valued hyperparameters (``demo_starts``, ``kickstart`` in agents/hyperparams/*.yml):
the one parser of their common form and of the teacher they name.

A leaf module: the baselines' observer parses its options here too, so it imports nothing of
``agents`` (the teachers allowed come from the caller, :func:`agents.baselines.teachers`)."""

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


def check_teacher(
    key: str,
    name: Any,
    allowed: Iterable[str],
    also: Iterable[str] = (),
    what: str = "a baseline",
    field: str = "teacher",
) -> str:
    """``name`` if it is one of ``allowed`` (names of baselines: :func:`agents.baselines.teachers`)
    or of ``also``.

    Raises:
        ValueError: saying ``{key}.{field} must be {what}``, for any other name.
    """
    if name in set(also) or name in set(allowed):
        return str(name)
    raise ValueError(f"{key}.{field} must be {what}, got {name!r}")
