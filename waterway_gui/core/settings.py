"""Settings trees: typed dataclasses nested in dataclasses, read back from the JSON-like dicts
:func:`dataclasses.asdict` makes of them (run.json, a TOML file)."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from .errors import InputError

T = TypeVar("T")

_NON_FINITE = {"inf", "+inf", "-inf", "infinity", "+infinity", "-infinity", "nan"}


def from_dict(cls: type[T], data: Mapping[str, Any], strict: bool = False, where: str = "") -> T:
    """Rebuild the dataclass ``cls`` from ``data``: nested dataclasses from dicts, tuples from
    lists, non-finite floats from text ("inf"). A field absent from ``data`` keeps its default
    (a file written by an older version); an unknown key is ignored (a newer version), or with
    ``strict`` raises :class:`InputError` naming it (``where``: the dotted path of ``data``)."""
    if not isinstance(data, Mapping):
        raise InputError(f"{where.rstrip('.') or 'settings'} must be a table of settings, not {data!r}")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    unknown = sorted(set(data) - set(names))
    if strict and unknown:
        raise InputError(f"unknown setting(s) {', '.join(where + k for k in unknown)} "
                         f"(known: {', '.join(where + k for k in names)})")
    kw = {name: _value(hints[name], data[name], strict, f"{where}{name}") for name in names if name in data}
    try:
        return cls(**kw)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{where.rstrip('.') or cls.__name__}: {exc}") from exc


def _members(hint: Any) -> tuple:
    """The types a hint allows, ``None`` left out (``float | None`` -> ``(float,)``)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return tuple(t for t in typing.get_args(hint) if t is not type(None))
    return (hint,)


def _value(hint: Any, value: Any, strict: bool, where: str) -> Any:
    """One field's value rebuilt as its type hint says."""
    if value is None:
        return None
    members = _members(hint)
    for t in members:
        if dataclasses.is_dataclass(t) and isinstance(value, Mapping):
            return from_dict(t, value, strict, where + ".")
        if typing.get_origin(t) is tuple and isinstance(value, (list, tuple)):
            args = [a for a in typing.get_args(t) if a is not Ellipsis]
            return tuple(_value(args[0] if args else Any, v, strict, where) for v in value)
    if float in members and str not in members and isinstance(value, str) and value.lower() in _NON_FINITE:
        return float(value)
    return value


def leaves(obj: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """Every setting of a dataclass tree as (dotted name, value), nested dataclasses flattened
    (``ekf.tau_s``), in the order the dataclasses declare them."""
    out: list[tuple[str, Any]] = []
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            out += leaves(value, f"{prefix}{f.name}.")
        else:
            out.append((prefix + f.name, value))
    return out


def holds(data: Mapping[str, Any], dotted: str) -> bool:
    """Whether the nested dict ``data`` sets the dotted name (``ekf.tau_s``)."""
    head, _, rest = dotted.partition(".")
    if not isinstance(data, Mapping) or head not in data:
        return False
    return holds(data[head], rest) if rest else True
