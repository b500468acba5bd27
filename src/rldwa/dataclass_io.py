"""Frozen dataclasses from YAML: field checks, type coercion and recursive merging.

Generic machinery behind :mod:`rldwa.config` (which knows the parameter groups): an unknown key
is an error naming it and the nearest valid key, a value of the wrong type an error naming the
field.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import typing
from collections.abc import Mapping
from typing import Any, Literal

from rldwa.errors import ConfigError
from rldwa.safeio import short


def _positive(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigError(f"{_group(obj)}.{n} must be a positive number, got {short(v)}")


def _nonnegative(obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise ConfigError(f"{_group(obj)}.{n} must be a non-negative number, got {short(v)}")


def _fraction(obj: Any, *names: str, closed: bool = False) -> None:
    for n in names:
        v = getattr(obj, n)
        ok = isinstance(v, (int, float)) and math.isfinite(v) and 0.0 <= v and (
            v <= 1.0 if closed else v < 1.0)
        if not ok:
            raise ConfigError(
                f"{_group(obj)}.{n} must lie in [0, 1{']' if closed else ')'}, got {short(v)}")


def _one_of(obj: Any, name: str, options: tuple[str, ...]) -> None:
    """``obj.name`` must be one of ``options`` (the names of a ``Literal`` field)."""
    v = getattr(obj, name)
    if v not in options:
        shown = " or ".join(repr(o) for o in options)
        raise ConfigError(f"{_group(obj)}.{name} must be {shown}, got {v!r}")


def _group(obj: Any) -> str:
    return type(obj).__name__.removesuffix("Config").lower() or "config"


def suggest(name: str, valid: typing.Iterable[str]) -> str:
    """Return ``" (did you mean 'x'?)"`` for the nearest valid name, or ``""``."""
    close = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.5)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _coerce(value: Any, tp: Any, where: str) -> Any:
    """Check/convert a YAML scalar to the field's annotated type."""
    origin = typing.get_origin(tp)
    if origin is Literal:
        if value not in typing.get_args(tp):
            raise ConfigError(f"{where} must be one of {list(typing.get_args(tp))}, "
                              f"got {short(value)}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{where} must be a number, got {short(value)}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                return int(value)
            raise ConfigError(f"{where} must be an integer, got {short(value)}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where} must be true or false, got {short(value)}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where} must be a string, got {short(value)}")
        return value
    return value


def merge_dataclass(base: Any, overrides: Mapping[str, Any], where: str = "") -> Any:
    """Return a copy of the frozen dataclass ``base`` with ``overrides`` applied recursively.

    Raises
    ------
    ConfigError
        On an unknown key (with the nearest valid key suggested) or a value of the wrong type.
    """
    if not isinstance(overrides, Mapping):
        raise ConfigError(f"{where or 'config'} must be a mapping, got {type(overrides).__name__}")
    hints = typing.get_type_hints(type(base))
    fields = {f.name: f for f in dataclasses.fields(base)}
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in fields:
            raise ConfigError(f"unknown key {short(path)}{suggest(str(key)[:100], fields)}")
        current = getattr(base, key)
        if dataclasses.is_dataclass(current):
            changes[key] = merge_dataclass(current, value or {}, path)
        else:
            changes[key] = _coerce(value, hints[key], path)
    try:
        return dataclasses.replace(base, **changes)
    except ConfigError as exc:
        raise ConfigError(f"{where + ': ' if where else ''}{exc}") from None
