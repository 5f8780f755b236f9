"""Config dataclasses <-> JSON-able dicts, strictly.

``config_to_dict`` turns a (nested) dataclass into plain dicts and lists (tuples become lists,
Enums their values, dict keys strings; numbers, strings, booleans and None stay), the form stored
in checkpoints and ONNX metadata. ``config_from_dict`` rebuilds the dataclass from the field type
hints: nested dicts become nested dataclasses, lists tuples, Enum values Enums, integers floats where a
float is expected; an unknown key or an ill-typed value is a ``ConfigError`` naming the field
(``dict`` and ``Any`` fields are taken as they are). Keys left out take the field's default, so
old files stay readable when a field is added. ``merge_config`` applies a (nested) dict of
overrides on top of a config: nested dicts merge key by key, other values replace, and an
override of a setting the config does not have is a ``ConfigError``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from enum import Enum
from typing import Any, TypeVar

from topics.errors import ConfigError

T = TypeVar("T")


def config_to_dict(config: Any) -> Any:
    """Dataclass -> dict of JSON-able values (recursively)."""
    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        return {f.name: config_to_dict(getattr(config, f.name)) for f in dataclasses.fields(config)}
    if isinstance(config, Enum):
        return config.value
    if isinstance(config, (tuple, list)):
        return [config_to_dict(v) for v in config]
    if isinstance(config, dict):
        return {str(k): config_to_dict(v) for k, v in config.items()}
    return config


def config_from_dict(cls: type[T], data: Any, where: str = "config") -> T:
    """Build dataclass ``cls`` from ``data``; ``ConfigError`` names the bad key and the allowed ones."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where}: expected a table of settings, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"{where}: unknown setting {unknown[0]!r}; allowed: {', '.join(sorted(names))}")
    values = {key: _coerce(hints[key], value, f"{where}.{key}") for key, value in data.items()}
    return cls(**values)


def merge_config(config: T, overrides: dict[str, Any], where: str = "config") -> T:
    """``config`` with ``overrides`` (possibly nested dicts for nested dataclasses) applied."""
    current = config_to_dict(config)
    return config_from_dict(type(config), _deep_merge(current, overrides, where), where)


def _deep_merge(base: dict, overrides: dict, where: str) -> dict:
    merged = dict(base)
    for key, value in overrides.items():
        if key not in base:
            raise ConfigError(f"{where}: unknown setting {key!r}; allowed: {', '.join(sorted(base))}")
        if isinstance(value, dict) and isinstance(base[key], dict):
            merged[key] = _deep_merge(base[key], value, f"{where}.{key}")
        else:
            merged[key] = value
    return merged


def _coerce(hint: Any, value: Any, where: str) -> Any:
    """``value`` as the type ``hint`` names; ``ConfigError`` naming ``where`` otherwise."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        return _coerce_union(typing.get_args(hint), value, where)
    if dataclasses.is_dataclass(hint):
        return config_from_dict(hint, value, where)
    if isinstance(hint, type) and issubclass(hint, Enum):
        return _coerce_enum(hint, value, where)
    if origin is tuple:
        return _coerce_tuple(typing.get_args(hint), value, where)
    if hint in _SCALARS:
        accepts, expected = _SCALARS[hint]
        if not accepts(value):
            raise ConfigError(f"{where}: expected {expected}, got {value!r}")
        return float(value) if hint is float else value
    if origin is dict or hint is dict or hint is Any:
        return value
    raise ConfigError(f"{where}: unsupported setting type {hint!r}")


_SCALARS: dict[type, tuple[Any, str]] = {
    float: (lambda v: isinstance(v, (int, float)) and not isinstance(v, bool), "a number"),
    int: (lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
    bool: (lambda v: isinstance(v, bool), "true or false"),
    str: (lambda v: isinstance(v, str), "a string"),
}
"""Scalar setting types: (accepts(value), what the error says was expected). bool is not a number."""


def _coerce_union(options: tuple, value: Any, where: str) -> Any:
    """The first option of ``X | Y | None`` that accepts ``value`` (None where allowed)."""
    if value is None and type(None) in options:
        return None
    errors = []
    for option in options:
        if option is type(None):
            continue
        try:
            return _coerce(option, value, where)
        except ConfigError as exc:
            errors.append(str(exc))
    raise ConfigError(errors[0] if errors else f"{where}: bad value {value!r}")


def _coerce_enum(enum: type[Enum], value: Any, where: str) -> Enum:
    try:
        return enum(value)
    except ValueError:
        allowed = ", ".join(str(m.value) for m in enum)
        raise ConfigError(f"{where}: {value!r} is not one of: {allowed}") from None


def _coerce_tuple(args: tuple, value: Any, where: str) -> tuple:
    """``tuple[X, ...]`` (any length) or ``tuple[X, Y]`` (that length) from a list."""
    if not isinstance(value, (list, tuple)):
        raise ConfigError(f"{where}: expected a list, got {value!r}")
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_coerce(args[0], v, where) for v in value)
    if len(args) != len(value):
        raise ConfigError(f"{where}: expected {len(args)} values, got {len(value)}")
    return tuple(_coerce(a, v, where) for a, v in zip(args, value))
