"""Typed configuration from plain dictionaries (TOML), with errors that name the key.

``build(Cls, data, where)`` fills the dataclass ``Cls`` from ``data``: unknown keys, wrong types
and missing required fields each raise one :class:`BmoInputError` such as
``missions/x.toml: bmo.step_size: expected a number > 0, got -1``. Dataclasses may validate
further in ``__post_init__`` by raising ``ValueError`` with ``"key: message"``; the path is added.

A :class:`Tagged` union (``class FieldCfg(Tagged)``) is a table whose ``type`` key picks one of
its registered variant dataclasses (``fire``, ``lamps``, ...); an unknown ``type`` is one error
listing the known ones.

Types are strict: a bool is not a number (``true`` is not 1), a string is not a bool (``"no"`` is
not true), an integer field takes no ``1.5``. Every number is finite and at most
:data:`MAX_MAGNITUDE` in size; a field declared with :func:`num` also checks its range (for a list
of numbers, every element), so ranges are stated once, next to the field.

:func:`check_budget` is the one resource gate: an estimate of the memory and time a run needs,
refused with one line when it cannot fit this machine unless large runs are allowed
(``--allow-large`` or ``BMO3D_ALLOW_LARGE=1``). :func:`number_arg` is the same number checker
for command-line flags; :func:`parse_value` reads a value given as text (``--set``, ``--grid``).
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import types
import typing
from typing import Any, ClassVar, Literal, TypeVar, Union

from bmo3d.core.errors import BmoInputError

#: The largest magnitude of any number in a configuration. No mission quantity (metres, seconds,
#: watts) comes near it, and squares and products of such numbers stay far from overflow.
MAX_MAGNITUDE = 1e12
#: The largest magnitude of an integer (counts, seeds, indices): what numpy's int64 holds.
MAX_INTEGER = 2**63 - 1
#: How deeply tables and lists may nest in a configuration.
MAX_DEPTH = 32


@dataclasses.dataclass(frozen=True)
class Range:
    """Bounds of a number: ``gt``/``ge`` below, ``lt``/``le`` above (``None``: unbounded)."""

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    integer: bool = False

    def holds(self, x) -> bool:
        return (
            (self.gt is None or x > self.gt)
            and (self.ge is None or x >= self.ge)
            and (self.lt is None or x < self.lt)
            and (self.le is None or x <= self.le)
        )

    def describe(self) -> str:
        what = "an integer" if self.integer else "a number"
        lo = (
            (f"({_g(self.gt)}" if self.gt is not None else f"[{_g(self.ge)}")
            if (self.gt, self.ge) != (None, None)
            else None
        )
        hi = (
            (f"{_g(self.lt)})" if self.lt is not None else f"{_g(self.le)}]")
            if (self.lt, self.le) != (None, None)
            else None
        )
        if lo and hi:
            return f"{what} in {lo}, {hi}"
        if lo:
            return f"{what} {'>' if self.gt is not None else '>='} {lo[1:]}"
        if hi:
            return f"{what} {'<' if self.lt is not None else '<='} {hi[:-1]}"
        return what


_Variant = TypeVar("_Variant", bound=type)


class Tagged:
    """Base of a tagged union of config dataclasses: :func:`build` makes the variant its ``type`` names.

    A union derives from ``Tagged`` (``class MotionCfg(Tagged)``); each variant is a dataclass that
    derives from the union, declares ``type: Literal["name", ...]`` and is added with
    :meth:`variant`. A table without ``type`` is the variant named by the union's ``default``.
    """

    variants: ClassVar[dict[str, type]]
    default: ClassVar[str | None] = None
    type: Any  # each variant's Literal

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if Tagged in cls.__bases__:
            cls.variants = {}

    @classmethod
    def variant(cls, sub: _Variant) -> _Variant:
        """Add the dataclass ``sub`` under each name of its ``type`` (a class decorator)."""
        for tag in typing.get_args(typing.get_type_hints(sub)["type"]):
            cls.variants[tag] = sub
        return sub


class Named:
    """Base of a table whose ``name`` key picks, when it is read, the dataclass its other keys fill
    (a mission's ``[planner]``: the planner named may come from a plugin). A subclass is a dataclass
    with ``name`` and ``config`` fields and a classmethod ``resolve(name) -> type | None`` (None:
    the table takes no other key); :func:`build` fills ``config`` from the rest of the table."""

    name: Any
    config: Any

    @classmethod
    def resolve(cls, name: str) -> type | None:
        raise NotImplementedError


def _named(tp, value, where: str):
    if not isinstance(value, dict):
        raise BmoInputError(f"{where}: expected a table, got {value!r}")
    name = value.get("name", tp.__dataclass_fields__["name"].default)
    if not isinstance(name, str):
        raise BmoInputError(f"{where}.name: expected a string, got {name!r}")
    try:
        cfg = tp.resolve(name)
    except BmoInputError as exc:
        raise BmoInputError(f"{where}.{exc}") from None
    rest = {k: v for k, v in value.items() if k != "name"}
    if cfg is None:
        if rest:
            raise BmoInputError(f"{where}.{sorted(rest)[0]}: unknown key; the planner {name!r} takes only name")
        return tp(name=name, config=None)
    return tp(name=name, config=build(cfg, rest, where))


def _is_union(tp) -> bool:
    return isinstance(tp, type) and issubclass(tp, Tagged) and Tagged in tp.__bases__


def _tagged(tp, value, where: str):
    if not isinstance(value, dict):
        raise BmoInputError(f"{where}: expected a table, got {value!r}")
    tag = value.get("type", tp.default)
    if not isinstance(tag, str) or tag not in tp.variants:
        known = ", ".join(repr(t) for t in tp.variants)
        if "type" not in value:
            raise BmoInputError(f"{where}.type: missing; expected one of {known}")
        raise BmoInputError(f"{where}.type: expected one of {known}, got {tag!r}")
    return build(tp.variants[tag], {"type": tag, **value}, where)


def _g(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def num(
    default: Any = dataclasses.MISSING, *, gt=None, ge=None, lt=None, le=None, default_factory=dataclasses.MISSING
) -> Any:
    """A dataclass field whose number (or every number of whose list) must lie in the given range
    (typed ``Any``, as :func:`dataclasses.field` is to a type checker, so it fits any annotation)."""
    meta = {"range": Range(gt, ge, lt, le)}
    if default_factory is not dataclasses.MISSING:
        return dataclasses.field(default_factory=default_factory, metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


def check_range(value, rng: Range, where: str):
    """``value`` (a number, a list of them, or ``None``) if every number lies in ``rng``."""
    if value is None or isinstance(value, (str, bool)):
        return value
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            check_range(v, rng, f"{where}[{i}]")
        return value
    if isinstance(value, (int, float)) and not rng.holds(value):
        if isinstance(value, int):
            rng = dataclasses.replace(rng, integer=True)
        raise BmoInputError(f"{where}: expected {rng.describe()}, got {value!r}")
    return value


def finite_number(value, where: str, integer: bool = False):
    """``value`` as a float (or an int): refuses bools, strings, NaN, inf and huge magnitudes."""
    if integer:
        if isinstance(value, bool) or not isinstance(value, int):
            raise BmoInputError(f"{where}: expected an integer, got {value!r}")
        if abs(value) > MAX_INTEGER:
            raise BmoInputError(f"{where}: expected an integer of magnitude at most 2**63 - 1, got {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BmoInputError(f"{where}: expected a number, got {value!r}")
    if isinstance(value, int) and abs(value) > MAX_MAGNITUDE:
        raise BmoInputError(f"{where}: expected a number of magnitude at most {MAX_MAGNITUDE:g}, got {value!r}")
    if not math.isfinite(value):
        raise BmoInputError(f"{where}: expected a finite number, got {value!r}")
    if abs(value) > MAX_MAGNITUDE:
        raise BmoInputError(f"{where}: expected a number of magnitude at most {MAX_MAGNITUDE:g}, got {value!r}")
    return float(value)


def check_tree(data, where: str, depth: int = 0) -> None:
    """Refuse non-finite or huge numbers and too-deep nesting anywhere in ``data`` (free-form tables too)."""
    if depth > MAX_DEPTH:
        raise BmoInputError(f"{where}: nested more than {MAX_DEPTH} deep")
    if isinstance(data, dict):
        for k, v in data.items():
            check_tree(v, f"{where}.{k}" if where else str(k), depth + 1)
    elif isinstance(data, (list, tuple)):
        for i, v in enumerate(data):
            check_tree(v, f"{where}[{i}]", depth + 1)
    elif isinstance(data, float):
        finite_number(data, where)
    elif isinstance(data, int) and not isinstance(data, bool):
        finite_number(data, where, integer=True)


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
    if dataclasses.is_dataclass(tp) or _is_union(tp):
        return "a table"
    if origin in (Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(tp) if a is not type(None))
    return str(tp)


def _convert(tp, value, where: str):
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        check_tree(value, where)
        return value
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        for a in args:
            if a is type(None):
                continue
            try:
                return _convert(a, value, where)
            except BmoInputError as exc:
                if len([b for b in args if b is not type(None)]) == 1:
                    raise exc from None
        raise BmoInputError(f"{where}: expected {_describe(tp)}, got {value!r}")
    if tp is float:
        return finite_number(value, where)
    if tp is int:
        return finite_number(value, where, integer=True)
    if tp is bool:
        if not isinstance(value, bool):
            raise BmoInputError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise BmoInputError(f"{where}: expected a string, got {value!r}")
        return value
    if origin is Literal:
        if isinstance(value, bool) or value not in args:
            raise BmoInputError(f"{where}: expected {_describe(tp)}, got {value!r}")
        return value
    if origin in (list, tuple):
        if not isinstance(value, (list, tuple)):
            raise BmoInputError(f"{where}: expected a list, got {value!r}")
        if origin is tuple and args and Ellipsis not in args:
            if len(value) != len(args):
                raise BmoInputError(f"{where}: expected a list of {len(args)}, got {value!r}")
            return tuple(_convert(a, v, f"{where}[{i}]") for i, (a, v) in enumerate(zip(args, value, strict=True)))
        item = args[0] if args else Any
        return [_convert(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
    if tp is dict or origin is dict:
        if not isinstance(value, dict):
            raise BmoInputError(f"{where}: expected a table, got {value!r}")
        check_tree(value, where)
        return dict(value)
    if _is_union(tp):
        return _tagged(tp, value, where)
    if isinstance(tp, type) and issubclass(tp, Named):
        return _named(tp, value, where)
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
            if "range" in f.metadata:
                check_range(kwargs[name], f.metadata["range"], f"{prefix}{name}")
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


def parse_value(text: str, where: str = "value"):
    """A value given as text, read as TOML would read it (``0.05``, ``true``, ``[1, 2]``); anything
    else (a bare word) stays text. ``where`` names it in the one error: nesting too deep."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise BmoInputError(f"{where}: nested too deeply (at most {MAX_DEPTH} levels)") from None
