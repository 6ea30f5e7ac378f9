"""The generic part of the scenario room: dataclass sections (de)serialised by their type
annotations (SPEC 4.1).

:class:`Section` is the base of every scenario dataclass: ``from_dict``/``to_dict``,
``replace`` and ``with_values`` (dotted paths), with values converted to the annotated
shape (lists → tuples where a field is a tuple, dicts → sections). :func:`plain` turns
a section into nested plain Python, the binding's input; :func:`drop_none` prepares it
for TOML. Nothing here knows a field of the arm (that is :mod:`flexarm.scenarios.schema`).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Mapping, Optional, Union

__all__ = ["Section", "SCALARS", "plain", "field_names", "drop_none"]

def _is_section(tp) -> bool:
    return isinstance(tp, type) and issubclass(tp, Section)


def _optional_inner(tp):
    """``Optional[X]`` → X, anything else → None."""
    origin = typing.get_origin(tp)
    if origin is Union or (hasattr(types, "UnionType") and origin is types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return None


def _convert(tp, value, path: str):
    """Bring ``value`` (plain python, e.g. from TOML) to the shape annotated by ``tp``."""
    inner = _optional_inner(tp)
    if inner is not None:
        return None if value is None else _convert(inner, value, path)
    if _is_section(tp):
        if isinstance(value, tp):
            return value
        if isinstance(value, Mapping):
            return tp._from_mapping(value, path)
        raise ValueError(f"{path}: expected a table/dict for {tp.__name__}, got {type(value).__name__}")
    origin = typing.get_origin(tp)
    if origin in (tuple, list):
        if isinstance(value, (str, bytes, Mapping)) or not hasattr(value, "__iter__"):
            raise ValueError(f"{path}: expected a sequence, got {type(value).__name__}")
        args = typing.get_args(tp)
        elem = args[0] if args else Any
        items = [_convert(elem, v, f"{path}[{i}]") for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if tp is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if hasattr(value, "item") and not isinstance(value, (list, tuple)):  # numpy scalar
        try:
            return _convert(tp, value.item(), path)
        except (TypeError, ValueError):
            pass
    return value  # type/range checks happen in Rust


SCALARS = (float, int, str, bool, type(None))
_FIELD_NAMES: dict = {}


def plain(value, memo: Optional[dict] = None):
    """Nested plain python types: dataclasses → dict, tuples → lists, numpy → python.
    (Sweeps convert every scenario: scalars return first, field names are cached.)
    With ``memo`` (see :func:`flexarm.scenarios.wire.wire_dicts`) a section object met before gives the dict
    made for it then, the same object."""
    if type(value) in SCALARS:
        return value
    if isinstance(value, Section):
        if memo is not None:
            hit = memo.get(id(value))
            if hit is not None:
                return hit[1]
        out = {k: plain(getattr(value, k), memo) for k in field_names(type(value))}
        if memo is not None:
            memo[id(value)] = (value, out)  # holds value, so its id is not reused meanwhile
        return out
    if isinstance(value, (list, tuple)):
        return [plain(v, memo) for v in value]
    if isinstance(value, dict):
        return {k: plain(v, memo) for k, v in value.items()}
    if hasattr(value, "tolist"):  # numpy array or scalar
        return plain(value.tolist())
    return value


def field_names(cls) -> tuple:
    names = _FIELD_NAMES.get(cls)
    if names is None:
        names = _FIELD_NAMES[cls] = tuple(f.name for f in dataclasses.fields(cls))
    return names


def drop_none(value):
    if isinstance(value, dict):
        return {k: drop_none(v) for k, v in value.items() if v is not None}
    if isinstance(value, list):
        if any(v is None for v in value):
            raise ValueError("TOML cannot store None inside a list")
        return [drop_none(v) for v in value]
    return value


class Section:
    """Shared behaviour of every scenario dataclass."""

    @classmethod
    def _hints(cls) -> dict:
        # Resolving annotations is the costly part of from_dict: once per class.
        cached = cls.__dict__.get("_hints_cache")
        if cached is None:
            cached = typing.get_type_hints(cls)
            cls._hints_cache = cached
        return cached

    @classmethod
    def _from_mapping(cls, data: Mapping, path: str = ""):
        names = {f.name for f in dataclasses.fields(cls)}
        hints = cls._hints()
        kwargs = {}
        for key, value in data.items():
            full = f"{path}.{key}" if path else str(key)
            if key not in names:
                raise ValueError(f"unknown key {full!r} for {cls.__name__}")
            kwargs[key] = _convert(hints[key], value, full)
        return cls(**kwargs)

    @classmethod
    def from_dict(cls, data: Mapping):
        """Build from a nested dict (inverse of :meth:`to_dict`); missing keys take defaults."""
        if not isinstance(data, Mapping):
            raise ValueError(f"data: expected a dict, got {type(data).__name__}")
        return cls._from_mapping(data)

    def to_dict(self) -> dict:
        """Nested plain python (dict, list, float, int, bool, str, None); the binding's input."""
        return plain(self)

    def replace(self, **changes):
        """A copy with the given top-level fields changed (``dataclasses.replace``)."""
        return dataclasses.replace(self, **changes)

    def with_values(self, values: Mapping[str, Any]):
        """A copy with fields set by dotted path, e.g. ``{"controller.observer.g": 20}``.

        Values are converted like :meth:`from_dict` input (lists → tuples where the
        field is a tuple, dicts → dataclasses). An unknown path raises ``ValueError``
        naming it; a path through a ``None`` sub-object (e.g. ``controller.model.*``
        while ``model`` is ``None``) raises too — set the sub-object first.
        """
        out = self
        for dotted, value in values.items():
            out = out._set_path(str(dotted).split("."), value, str(dotted))
        return out

    def _set_path(self, parts: list, value, dotted: str):
        name = parts[0]
        names = {f.name for f in dataclasses.fields(self)}
        if name not in names:
            raise ValueError(f"unknown key {dotted!r}: {type(self).__name__} has no field {name!r}")
        if len(parts) == 1:
            return dataclasses.replace(self, **{name: _convert(self._hints()[name], value, dotted)})
        child = getattr(self, name)
        if child is None:
            raise ValueError(f"{dotted!r}: section {name!r} is None; assign it first "
                             f"(e.g. a Plant for controller.model), then set its fields")
        if not isinstance(child, Section):
            raise ValueError(f"unknown key {dotted!r}: {name!r} is not a nested section")
        return dataclasses.replace(self, **{name: child._set_path(parts[1:], value, dotted)})
