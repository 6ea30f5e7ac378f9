"""The wire format of a batch of scenarios for the core (``_core.simulate_scenarios``).

:func:`wire_dicts` converts a batch to dicts, sharing the dict of a section object that
several scenarios share; :func:`wire_edits` sends the first scenario whole and the
others as dotted edits of it, found by identity (``with_values`` and ``replace`` keep
untouched sections), so a sweep's batch costs the few swept paths, not whole dicts.
"""

from __future__ import annotations

import math
from typing import Optional

from .section import SCALARS, Section, field_names, plain

__all__ = ["wire_dicts", "wire_edits"]


def wire_dicts(scenarios) -> list:
    """``[s.to_dict() for s in scenarios]`` for the core, where a section object shared
    by several scenarios (``with_values`` keeps the untouched ones) is converted once and
    its dict shared between theirs: read-only input, 4× faster for a sweep's batch."""
    memo: dict = {}
    return [plain(s, memo) for s in scenarios]


def _finite(value) -> bool:
    """Whether every number in a plain value is finite (JSON has no NaN or ±inf)."""
    if type(value) is float:
        return math.isfinite(value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    return True


def _edits_of(base, s, prefix: str, out: dict) -> None:
    """The dotted edits turning section ``base`` into ``s`` (same class) into ``out``:
    a field that is the same object or an equal scalar is skipped, a section of the
    same class is compared field by field, anything else is set whole (plain)."""
    for name in field_names(type(s)):
        a, b = getattr(base, name), getattr(s, name)
        if a is b:
            continue
        if isinstance(b, Section) and type(a) is type(b):
            _edits_of(a, b, f"{prefix}{name}.", out)
        elif type(b) not in SCALARS or type(a) is not type(b) or a != b:
            out[prefix + name] = plain(b)


def wire_edits(scenarios) -> Optional[tuple]:
    """A batch for the core as ``(base, edits)``: the first scenario's dict and, per
    scenario, the dotted paths → values that turn it into that scenario
    (``_core.simulate_scenarios(edits, base=base)``). ``with_values`` and ``replace``
    keep the untouched sections and values, so a sweep's scenarios differ from the
    first by identity in the few swept paths, found without converting the rest.
    None when a number is not finite (JSON carries the edits in the core): the
    batch then goes as whole dicts (:func:`wire_dicts`)."""
    first = scenarios[0]
    base = first.to_dict()
    if not _finite(base):
        return None
    edits = []
    for s in scenarios:
        e: dict = {}
        _edits_of(first, s, "", e)
        if not _finite(e):
            return None
        edits.append(e)
    return base, edits
