"""Settings trees: typed dataclasses nested in dataclasses, read back from the JSON-like dicts
:func:`dataclasses.asdict` makes of them (run.json, a TOML file, a project), each value checked
for the kind its type hint declares; each dataclass checks the domain of its own values in its
``__post_init__`` (:func:`check_choices`, :func:`require`)."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any, TypeVar

from .errors import InputError

T = TypeVar("T")

_NON_FINITE = {"inf", "+inf", "-inf", "infinity", "+infinity", "-infinity", "nan"}


class SettingError(InputError):
    """A setting of the wrong kind or outside its domain; ``key`` is its dotted name."""

    def __init__(self, reason: str, key: str = "", path=None) -> None:
        self.key = key
        self.detail = reason
        super().__init__(f"{key}: {reason}" if key else reason, path)


def choice(default: str, options: Iterable[str], label: str) -> Any:
    """A field whose value is one of ``options`` (``label`` names it in messages and forms)."""
    return dataclasses.field(default=default, metadata={"choices": tuple(options), "label": label})


def choices_of(f: dataclasses.Field) -> tuple[str, ...] | None:
    """The values a field allows, if it declares them (:func:`choice`)."""
    return f.metadata.get("choices")


def check_choices(obj: Any) -> None:
    """Every :func:`choice` field of the dataclass ``obj`` holds one of its values."""
    for f in dataclasses.fields(obj):
        allowed = choices_of(f)
        value = getattr(obj, f.name)
        if allowed is not None and value not in allowed:
            raise SettingError(f"{f.metadata['label']} {value!r} is not one of {', '.join(allowed)}", f.name)


def require(ok: bool, key: str, expected: str, value: Any) -> None:
    """Raise :class:`SettingError` naming ``key`` unless ``ok`` (``expected``: what it must be)."""
    if not ok:
        raise SettingError(f"must be {expected}, not {value!r}", key)


def is_finite(v: Any) -> bool:
    """A finite number (not a boolean)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def from_dict(cls: type[T], data: Mapping[str, Any], strict: bool = False, where: str = "") -> T:
    """Rebuild the dataclass ``cls`` from ``data``: nested dataclasses from dicts, tuples from
    lists, non-finite floats from text ("inf"), each value checked for its kind. A field absent
    from ``data`` keeps its default (a file written by an older version); an unknown key is
    ignored (a newer version), or with ``strict`` raises :class:`SettingError` naming it
    (``where``: the dotted path of ``data``)."""
    if not isinstance(data, Mapping):
        raise SettingError(f"must be a table of settings, not {data!r}", where.rstrip("."))
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    unknown = sorted(set(data) - set(names))
    if strict and unknown:
        raise SettingError(f"unknown setting (known here: {', '.join(names)})", where + unknown[0])
    kw = {name: _value(hints[name], data[name], strict, f"{where}{name}") for name in names if name in data}
    try:
        return cls(**kw)
    except SettingError as exc:
        raise SettingError(exc.detail, where + exc.key if exc.key else where.rstrip(".")) from None
    except (TypeError, ValueError) as exc:
        raise SettingError(str(exc), where.rstrip(".") or cls.__name__) from exc


def known_part(cls: type, data: Any) -> dict[str, Any]:
    """The part of the nested dict ``data`` that names settings of the tree ``cls`` (a newer
    version's keys left out)."""
    if not isinstance(data, Mapping):
        return {}
    hints = typing.get_type_hints(cls)
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        if f.name not in data:
            continue
        sub = next((t for t in _members(hints[f.name]) if dataclasses.is_dataclass(t)), None)
        out[f.name] = known_part(sub, data[f.name]) if sub is not None and isinstance(data[f.name], Mapping) \
            else data[f.name]
    return out


def _members(hint: Any) -> tuple:
    """The types a hint allows, ``None`` left out (``float | None`` -> ``(float,)``)."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return tuple(t for t in typing.get_args(hint) if t is not type(None))
    return (hint,)


def _optional(hint: Any) -> bool:
    return typing.get_origin(hint) in (typing.Union, types.UnionType) and type(None) in typing.get_args(hint)


def _kind_name(t: Any) -> str:
    if typing.get_origin(t) is tuple:
        return "a list"
    if dataclasses.is_dataclass(t):
        return "a table"
    return {bool: "true or false", int: "a whole number", float: "a number", str: "text"}.get(t, str(t))


def _value(hint: Any, value: Any, strict: bool, where: str) -> Any:
    """One field's value rebuilt as its type hint says, or :class:`SettingError` naming it."""
    members = _members(hint)
    if value is None:
        if _optional(hint) or hint is Any:
            return None
        raise SettingError(f"must be {' or '.join(_kind_name(t) for t in members)}, not null", where)
    for t in members:
        if dataclasses.is_dataclass(t) and isinstance(value, Mapping):
            return from_dict(t, value, strict, where + ".")
        if typing.get_origin(t) is tuple and isinstance(value, (list, tuple)):
            args = [a for a in typing.get_args(t) if a is not Ellipsis]
            return tuple(_value(args[0] if args else Any, v, strict, where) for v in value)
        if t is bool and isinstance(value, bool):
            return value
        if t is int and isinstance(value, int) and not isinstance(value, bool):
            return value
        if t is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if t is str and isinstance(value, str):
            return value
        if t is Any:
            return value
    if float in members and str not in members and isinstance(value, str) and value.lower() in _NON_FINITE:
        return float(value)
    raise SettingError(f"must be {' or '.join(_kind_name(t) for t in members)}, not {value!r}", where)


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


@dataclass(frozen=True)
class Leaf:
    """One setting of a tree as a form shows it: its dotted name, kind, default and choices."""

    key: str
    kind: str                        # "bool", "int", "float", "str", "choice", "list" or "float|str"
    default: Any
    optional: bool = False           # None allowed (unset: the library's own choice)
    choices: tuple[str, ...] = ()
    label: str = ""


def describe(cls: type, prefix: str = "") -> list[Leaf]:
    """Every setting of the dataclass tree ``cls`` with its kind (:class:`Leaf`), from the field
    declarations alone (a new field is described by its type hint and default)."""
    hints = typing.get_type_hints(cls)
    out: list[Leaf] = []
    instance = cls() if all(f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
                            for f in dataclasses.fields(cls)) else None
    for f in dataclasses.fields(cls):
        hint = hints[f.name]
        members = _members(hint)
        default = getattr(instance, f.name) if instance is not None else (
            f.default if f.default is not dataclasses.MISSING else None)
        if len(members) == 1 and dataclasses.is_dataclass(members[0]):
            out += describe(members[0], f"{prefix}{f.name}.")
            continue
        if choices_of(f):
            kind = "choice"
        elif typing.get_origin(members[0]) is tuple:
            kind = "list"
        elif set(members) == {float, str}:
            kind = "float|str"
        else:
            kind = getattr(members[0], "__name__", "str")
        out.append(Leaf(prefix + f.name, kind, default, _optional(hint), choices_of(f) or (),
                        f.metadata.get("label", "")))
    return out


def holds(data: Mapping[str, Any], dotted: str) -> bool:
    """Whether the nested dict ``data`` sets the dotted name (``ekf.tau_s``)."""
    head, _, rest = dotted.partition(".")
    if not isinstance(data, Mapping) or head not in data:
        return False
    return holds(data[head], rest) if rest else True


def get_dotted(data: Mapping[str, Any], dotted: str, default: Any = None) -> Any:
    """The value the nested dict ``data`` holds at the dotted name, else ``default``."""
    head, _, rest = dotted.partition(".")
    if not isinstance(data, Mapping) or head not in data:
        return default
    return get_dotted(data[head], rest, default) if rest else data[head]


def set_dotted(data: dict[str, Any], dotted: str, value: Any) -> None:
    """Set the dotted name in the nested dict ``data``, making the tables on its way."""
    head, _, rest = dotted.partition(".")
    if rest:
        sub = data.get(head)
        if not isinstance(sub, dict):
            sub = data[head] = {}
        set_dotted(sub, rest, value)
    else:
        data[head] = value


def drop_dotted(data: dict[str, Any], dotted: str) -> None:
    """Remove the dotted name from ``data`` (and the tables it leaves empty)."""
    head, _, rest = dotted.partition(".")
    if head not in data:
        return
    if rest and isinstance(data[head], dict):
        drop_dotted(data[head], rest)
        if not data[head]:
            del data[head]
    elif not rest:
        del data[head]


def merge(*layers: Mapping[str, Any]) -> dict[str, Any]:
    """The nested dicts merged key by key, a later one's value overriding an earlier one's
    (tables merged, not replaced)."""
    out: dict[str, Any] = {}
    for layer in layers:
        for k, v in layer.items():
            if isinstance(v, Mapping) and isinstance(out.get(k), dict):
                out[k] = merge(out[k], v)
            elif isinstance(v, Mapping):
                out[k] = merge(v)
            else:
                out[k] = v
    return out
