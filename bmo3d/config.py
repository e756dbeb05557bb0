"""Typed configuration from plain dictionaries (TOML), with errors that name the key.

``build(Cls, data, where)`` fills the dataclass ``Cls`` from ``data``: unknown keys, wrong types
and missing required fields each raise one :class:`BmoInputError` such as
``missions/x.toml: bmo.step_size: expected a number > 0, got -1``. Dataclasses may validate
further in ``__post_init__`` by raising ``ValueError`` with ``"key: message"``; the path is added.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, Literal, Union

from bmo3d.errors import BmoInputError


def _describe(tp) -> str:
    origin = typing.get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if origin in (list, tuple):
        return "a list"
    if origin in (dict,) or tp is dict:
        return "a table"
    if dataclasses.is_dataclass(tp):
        return "a table"
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(tp) if a is not type(None))
    return str(tp)


def _convert(tp, value, where: str):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(a, value, where)
            except BmoInputError as exc:
                errors.append(exc)
        raise BmoInputError(f"{where}: expected {_describe(tp)}, got {value!r}")
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise BmoInputError(f"{where}: expected a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise BmoInputError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise BmoInputError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise BmoInputError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is Literal:
        if value not in args:
            raise BmoInputError(f"{where}: expected {_describe(tp)}, got {value!r}")
        return value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise BmoInputError(f"{where}: expected a list, got {value!r}")
        item = args[0] if args else Any
        return [_convert(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if tp is dict or origin is dict:
        if not isinstance(value, dict):
            raise BmoInputError(f"{where}: expected a table, got {value!r}")
        return dict(value)
    if dataclasses.is_dataclass(tp):
        return build(tp, value, where)
    raise TypeError(f"unsupported config type {tp!r}")


def build(cls, data: Any, where: str = ""):
    """An instance of dataclass ``cls`` from the table ``data``; ``where`` prefixes every error."""
    prefix = f"{where}." if where else ""
    if not isinstance(data, dict):
        raise BmoInputError(f"{where or cls.__name__}: expected a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise BmoInputError(f"{prefix}{unknown[0]}: unknown key; expected one of {', '.join(fields)}")
    kwargs = {}
    for name, f in fields.items():
        if name in data:
            kwargs[name] = _convert(hints[name], data[name], f"{prefix}{name}")
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise BmoInputError(f"{prefix}{name}: missing; expected {_describe(hints[name])}")
    try:
        return cls(**kwargs)
    except BmoInputError as exc:
        raise BmoInputError(f"{prefix}{exc}") from None
    except ValueError as exc:
        raise BmoInputError(f"{prefix}{exc}") from None


def check(condition: bool, key: str, expected: str, got) -> None:
    """Raise ``ValueError("key: expected ..., got ...")`` unless ``condition`` (for ``__post_init__``)."""
    if not condition:
        raise ValueError(f"{key}: expected {expected}, got {got!r}")
