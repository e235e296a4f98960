"""Typed detector configuration: a frozen dataclass per detector, filled from spec options.

A detector declares its options once, as a frozen dataclass whose fields carry a default and
a one-line doc (:func:`option`), and names it in its ``Config`` class attribute::

    @dataclass(frozen=True)
    class AntipodalConfig:
        n_seeds: int = option(200, "seed points sampled per frame")

``NAME[key=value;...]`` (:mod:`simbench.api.registry`) fills it through :func:`build_config`:

- an unknown key is an error naming the allowed keys;
- a value is checked against the field's annotation (``int``, ``float`` (an int is
  accepted), ``bool`` (``true``/``false`` in any case too), ``str``, ``Literal[...]``,
  ``tuple[T, ...]``, ``X | None``) and is an error naming the field, the expected type and
  the value;
- a field that is itself a config dataclass takes dotted keys (``grasper.n_seeds=100``).

:func:`config_dict` is the resolved configuration as plain JSON data: the run manifest
records it and hashes it, so a changed default changes the run's configuration hash.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar, Union

__all__ = ["DetectorConfigError", "build_config", "config_dict", "config_docs", "option", "resolve_config"]

C = TypeVar("C")


class DetectorConfigError(ValueError):
    """A detector option is unknown or has a value of the wrong type (one-line message)."""


def option(default: Any, doc: str) -> Any:
    """A config field with ``default`` and a one-line ``doc`` (kept in the field's metadata)."""
    return dataclasses.field(default=default, metadata={"doc": doc})


def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is Literal:
        return " | ".join(repr(a) for a in typing.get_args(tp))
    if origin in (Union, types.UnionType):
        return " | ".join(_type_name(a) for a in typing.get_args(tp))
    if origin is tuple:
        args = typing.get_args(tp)
        return f"tuple[{_type_name(args[0])}, ...]" if args else "tuple"
    if tp is type(None):
        return "None"
    return getattr(tp, "__name__", str(tp))


def _coerce(tp: Any, value: Any) -> Any:
    """``value`` as a ``tp``, or raise TypeError."""
    origin = typing.get_origin(tp)
    if origin in (Union, types.UnionType):
        for arg in typing.get_args(tp):
            try:
                return _coerce(arg, value)
            except TypeError:
                continue
        raise TypeError
    if origin is Literal:
        if value in typing.get_args(tp) and type(value) in {type(a) for a in typing.get_args(tp)}:
            return value
        raise TypeError
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, (tuple, list)):
            raise TypeError
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_coerce(args[0], v) for v in value)
        if len(args) != len(value):
            raise TypeError
        return tuple(_coerce(a, v) for a, v in zip(args, value, strict=True))
    if tp is type(None):
        if value is None:
            return None
        raise TypeError
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false"):  # shell spelling
            return value.lower() == "true"
        raise TypeError
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise TypeError
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise TypeError
    if tp is str:
        if isinstance(value, str):
            return value
        raise TypeError
    if tp is Path:
        if isinstance(value, (str, Path)):
            return Path(value)
        raise TypeError
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if isinstance(value, tp):
            return value
        raise TypeError
    if isinstance(value, tp):
        return value
    raise TypeError


def build_config(cls: type[C], options: Mapping[str, Any], owner: str = "") -> C:
    """``cls`` with ``options`` applied over its defaults (module docstring for the rules)."""
    return resolve_config(cls, None, options, owner)


def resolve_config(cls: type[C], config: C | None, options: Mapping[str, Any], owner: str = "") -> C:
    """``config`` (default: ``cls()``) with ``options`` applied; raises :class:`DetectorConfigError`."""
    base = config if config is not None else cls()
    if not options:
        return base
    hints = _hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    flat: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    who = f"{owner}: " if owner else ""
    for key, value in options.items():
        head, dot, rest = key.partition(".")
        if head not in names:
            raise DetectorConfigError(f"{who}unknown option {key!r}; allowed: {', '.join(names)}")
        if dot:
            if not dataclasses.is_dataclass(hints[head]):
                raise DetectorConfigError(f"{who}option {head!r} has no fields ({key!r})")
            nested.setdefault(head, {})[rest] = value
        else:
            try:
                flat[key] = _coerce(hints[key], value)
            except TypeError:
                raise DetectorConfigError(f"{who}option {key!r} must be {_type_name(hints[key])}, "
                                          f"got {value!r}") from None
    for head, sub in nested.items():
        inner = flat.get(head, getattr(base, head))
        flat[head] = resolve_config(type(inner), inner, sub, f"{owner}.{head}" if owner else head)
    return dataclasses.replace(base, **flat)  # type: ignore[type-var]


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def config_dict(config: Any) -> dict[str, Any]:
    """The resolved configuration as JSON-ready data (nested configs as dicts, tuples as lists)."""
    out = _plain(config)
    assert isinstance(out, dict)
    return out


def config_docs(cls: type) -> list[tuple[str, str, Any, str]]:
    """``(name, type, default, doc)`` of every field of a config class, nested ones dotted."""
    rows: list[tuple[str, str, Any, str]] = []
    hints = _hints(cls)
    for f in dataclasses.fields(cls):
        default = f.default if f.default is not dataclasses.MISSING else None
        if dataclasses.is_dataclass(hints[f.name]):
            rows += [(f"{f.name}.{n}", t, d, doc) for n, t, d, doc in config_docs(hints[f.name])]
        else:
            rows.append((f.name, _type_name(hints[f.name]), default, f.metadata.get("doc", "")))
    return rows
