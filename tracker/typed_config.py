"""Typed, validated config dataclasses for the trackers' parameters.

A tracker's parameters arrive as JSON-like values (a registry variant, ``--param KEY=VALUE``,
a suite's TOML ``params``). Its config dataclass declares each one with a type annotation
(``bool``, ``int``, ``float``, ``str``) and, with :func:`param`, its range; calling
:func:`check_config` in ``__post_init__`` checks every field and stores it as its type, so a
bad value fails when the config is built, with one ``ValueError`` naming the parameter:

* ``bool`` takes only ``True`` / ``False``; ``int`` an integer (not a bool); ``float`` an
  integer or a float (not a bool), finite, stored as ``float``; ``str`` a string. NumPy
  scalars count as the Python type they hold.
* ``param(default, ge=..., gt=..., le=...)`` bounds a number, ``choices=`` a string.
"""
from __future__ import annotations

import math
import numbers
import typing
from dataclasses import field, fields
from typing import Any

import numpy as np

__all__ = ["param", "check_config"]


def param(default: Any, *, ge: float | None = None, gt: float | None = None, le: float | None = None,
          choices: tuple | None = None) -> Any:
    """A dataclass field with ``default`` and the range :func:`check_config` enforces:
    ``value >= ge``, ``value > gt``, ``value <= le``, ``value in choices`` (each if given)."""
    return field(default=default, metadata={"ge": ge, "gt": gt, "le": le, "choices": choices})


def _typed(name: str, kind: type, value: Any) -> Any:
    """``value`` as ``kind``; ValueError naming ``name`` when it is not one."""
    is_bool = isinstance(value, (bool, np.bool_))
    if kind is bool:
        if is_bool:
            return bool(value)
        raise ValueError(f"{name} must be true or false, got {value!r}")
    if kind is int:
        if isinstance(value, numbers.Integral) and not is_bool:
            return int(value)
        raise ValueError(f"{name} must be an integer, got {value!r}")
    if kind is float:
        if isinstance(value, numbers.Real) and not is_bool:
            v = float(value)
            if not math.isfinite(v):
                raise ValueError(f"{name} must be finite, got {value!r}")
            return v
        raise ValueError(f"{name} must be a number, got {value!r}")
    if kind is str:
        if isinstance(value, str):
            return value
        raise ValueError(f"{name} must be a string, got {value!r}")
    return value


def check_config(config: Any) -> None:
    """Check every field of the dataclass instance ``config`` against its annotation and its
    :func:`param` range, and store it as its type (works on frozen dataclasses); ValueError
    naming the first field that fails."""
    hints = typing.get_type_hints(type(config))
    for f in fields(config):
        value = _typed(f.name, hints.get(f.name), getattr(config, f.name))
        m = f.metadata
        if m.get("choices") is not None and value not in m["choices"]:
            raise ValueError(f"{f.name} must be one of {', '.join(map(repr, m['choices']))}, got {value!r}")
        for key, ok, word in (("ge", lambda v, b: v >= b, ">="), ("gt", lambda v, b: v > b, ">"),
                              ("le", lambda v, b: v <= b, "<=")):
            bound = m.get(key)
            if bound is not None and not ok(value, bound):
                raise ValueError(f"{f.name} must be {word} {bound}, got {value!r}")
        object.__setattr__(config, f.name, value)
