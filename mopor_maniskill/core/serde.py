"""Strict JSON <-> frozen-dataclass conversion for the project's data contracts.

`from_jsonable(cls, data, where)` walks the type hints of `cls` and raises one
:class:`ContractError` naming the source, the field path and what was expected. Nothing is
half-built: the dataclass is only constructed after every field converted.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import types
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

__all__ = ["ContractError", "from_jsonable", "to_jsonable"]


class ContractError(ValueError):
    """Raised when data does not match a contract; the message names source, field and expectation."""

    def __init__(self, source: str, field: str, expected: str, got: Any = dataclasses.MISSING):
        self.source = source
        self.field = field
        self.expected = expected
        detail = "" if got is dataclasses.MISSING else f", got {_short(got)}"
        super().__init__(f"{source}: field '{field or '<root>'}': expected {expected}{detail}")


def _short(v: Any) -> str:
    r = repr(v)
    return r if len(r) <= 80 else r[:77] + "..."


def to_jsonable(obj: Any) -> Any:
    """Convert a (nested) dataclass to plain JSON types: tuples become lists, enums their value."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(f"non-finite float {obj!r} cannot be written to JSON")
        return obj
    return obj


_hint_cache: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _hint_cache:
        _hint_cache[cls] = get_type_hints(cls)
    return _hint_cache[cls]


def from_jsonable(tp: Any, data: Any, source: str = "<data>", field: str = "") -> Any:
    """Convert JSON data to an instance of `tp`, raising :class:`ContractError` on the first mismatch."""
    origin = get_origin(tp)
    if tp is Any:
        return data
    if dataclasses.is_dataclass(tp):
        if not isinstance(data, dict):
            raise ContractError(source, field, f"an object for {tp.__name__}", data)
        hints = _hints(tp)
        kwargs = {}
        names = set()
        for f in dataclasses.fields(tp):
            names.add(f.name)
            sub = f"{field}.{f.name}" if field else f.name
            if f.name in data:
                kwargs[f.name] = from_jsonable(hints[f.name], data[f.name], source, sub)
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ContractError(source, sub, "a value (required field is missing)")
        unknown = sorted(set(data) - names)
        if unknown:
            raise ContractError(source, f"{field}.{unknown[0]}" if field else unknown[0],
                                f"one of the known fields of {tp.__name__}", "an unknown field")
        try:
            return tp(**kwargs)
        except (ValueError, TypeError) as exc:
            if isinstance(exc, ContractError):
                raise
            raise ContractError(source, field, f"a valid {tp.__name__} ({exc})") from None
    if origin is Literal:
        allowed = get_args(tp)
        if data not in allowed:
            raise ContractError(source, field, "one of " + ", ".join(repr(a) for a in allowed), data)
        return data
    if origin in (Union, types.UnionType):
        args = get_args(tp)
        if data is None and type(None) in args:
            return None
        errors = []
        for a in args:
            if a is type(None):
                continue
            try:
                return from_jsonable(a, data, source, field)
            except ContractError as exc:
                errors.append(exc.expected)
        raise ContractError(source, field, " or ".join(errors), data)
    if origin is tuple:
        args = get_args(tp)
        if not isinstance(data, (list, tuple)):
            raise ContractError(source, field, "a list", data)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(from_jsonable(args[0], v, source, f"{field}[{i}]") for i, v in enumerate(data))
        if len(data) != len(args):
            raise ContractError(source, field, f"a list of {len(args)} items", data)
        return tuple(from_jsonable(a, v, source, f"{field}[{i}]") for i, (a, v) in enumerate(zip(args, data)))
    if origin is dict:
        kt, vt = get_args(tp)
        if not isinstance(data, dict):
            raise ContractError(source, field, "an object", data)
        return {from_jsonable(kt, k, source, field): from_jsonable(vt, v, source, f"{field}.{k}")
                for k, v in data.items()}
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        try:
            return tp(data)
        except ValueError:
            raise ContractError(source, field, "one of " + ", ".join(repr(m.value) for m in tp), data) from None
    if tp is float:
        if isinstance(data, bool) or not isinstance(data, (int, float)) or not math.isfinite(data):
            raise ContractError(source, field, "a finite number", data)
        return float(data)
    if tp is bool:
        if not isinstance(data, bool):
            raise ContractError(source, field, "true or false", data)
        return data
    if tp is int:
        if isinstance(data, bool) or not isinstance(data, int):
            raise ContractError(source, field, "an integer", data)
        return data
    if tp is str:
        if not isinstance(data, str):
            raise ContractError(source, field, "a string", data)
        return data
    raise TypeError(f"serde: unsupported type {tp!r} at {field}")

