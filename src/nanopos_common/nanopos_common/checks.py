"""Validating a parameter mapping against a schema (pure: no rclpy).

``check_values(schema, values, owner)`` refuses unknown keys, wrong types, values out of bounds
and strings not among the choices, and returns the full mapping (defaults filled in, integers
given for floats as floats, empty strings dropped from string arrays: ``[""]`` is how a
parameters file writes an empty list of strings). A refusal is a ``ParameterError``: a
``ValueError`` whose one-line message reads ``rig parameter sample_rate_hz: must be >= 1000
and <= 1e+06, got -1.0`` and which carries the offending ``key`` (``keys`` for a rule on
several), the ``value`` and, for an array, the ``index`` of the item (from 1), so that a caller
can say where the user wrote it (``ParameterError.at``).

A settings module runs ``check_values`` first, then its rules across parameters, refusing with
``fail`` in the same form. ``finite`` and ``positive`` are the number checks of the pure
modules' arguments (a ``ValueError`` naming the argument: ``sample_time_s must be a finite
number > 0, got -1.0``).
"""
from __future__ import annotations

import math
import numbers
from typing import Any, Mapping, NoReturn, Sequence

from .schema import Parameter

__all__ = ["ParameterError", "check_values", "check_value", "fail", "constraint_text",
           "bound_text", "inclusive_bounds", "finite", "positive", "refuse_unknown_keys"]

_NO_VALUE = object()


class ParameterError(ValueError):
    """A parameter refused: ``{owner} parameter {key}: {reason}, got {value!r}``.

    ``keys`` names every parameter of a rule across several (``key`` is the first); ``index``
    is the item of an array (from 1) or ``None``; ``value`` is what was refused (absent when the
    reason says it all, e.g. an unknown parameter: then ``has_value`` is false).
    """

    def __init__(self, owner: str, keys: str | Sequence[str], reason: str,
                 value: Any = _NO_VALUE, *, index: int | None = None):
        self.owner = owner
        self.keys = (keys,) if isinstance(keys, str) else tuple(keys)
        self.key = self.keys[0]
        self.reason = reason
        self.value = None if value is _NO_VALUE else value
        self.has_value = value is not _NO_VALUE
        self.index = index
        super().__init__(self.at(f"{owner} parameter {self.where}"))

    @property
    def where(self) -> str:
        """The key as the message names it: ``mode_zeta[2]``, ``dac_min_v/dac_max_v``."""
        item = "" if self.index is None else f"[{self.index}]"
        return "/".join(self.keys) + item

    def at(self, where: str) -> str:
        """The message with ``where`` (e.g. a scenario path) in place of the parameter."""
        text = f"{where}: {self.reason}"
        return f"{text}, got {self.value!r}" if self.has_value else text


def _is_finite_number(value) -> bool:
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value))


def finite(name: str, value) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``name`` unless it is a finite number."""
    if not _is_finite_number(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def positive(name: str, value, *, allow_zero: bool = False) -> float:
    """``value`` as a float, or a ``ValueError`` naming ``name`` unless it is a finite number
    > 0 (>= 0 with ``allow_zero``)."""
    if not (_is_finite_number(value) and (value > 0 or (allow_zero and value == 0))):
        raise ValueError(f"{name} must be a finite number {'>=' if allow_zero else '>'} 0, "
                         f"got {value!r}")
    return float(value)


def refuse_unknown_keys(where: str, given, known, *, what: str = "") -> None:
    """A ``ValueError`` naming the first key of ``given`` not in ``known``, as the user wrote
    it: ``events.speed: unknown key for a payload event (known: kind, time_s)``; ``where``
    empty for the keys of a document's top level."""
    unknown = sorted(set(given) - set(known))
    if unknown:
        name = f"{where}.{unknown[0]}" if where else str(unknown[0])
        raise ValueError(f"{name}: unknown key{what} (known: {', '.join(sorted(known))})")


def fail(owner: str, keys: str | Sequence[str], value: Any, reason: str, *,
         index: int | None = None) -> NoReturn:
    """Refuse ``value`` of ``keys`` with a one-line reason (a ``ParameterError``)."""
    raise ParameterError(owner, keys, reason, value, index=index)


def bound_text(item: Parameter) -> str:
    """The bounds as words: ``> 0 and <= 1``, ``>= 1000``; empty when there are none."""
    parts = []
    if item.minimum is not None:
        parts.append(f"{'>' if item.exclusive_minimum else '>='} {item.minimum:g}")
    if item.maximum is not None:
        parts.append(f"{'<' if item.exclusive_maximum else '<='} {item.maximum:g}")
    return " and ".join(parts)


def _integer_text(item: Parameter) -> str:
    if item.minimum is not None and item.maximum is not None:
        return f"an integer in {item.minimum}..{item.maximum}"
    bounds = bound_text(item)
    return f"an integer {bounds}" if bounds else "an integer"


def _item_rule(item: Parameter) -> str:
    """What one value (or one item of an array) must be, after ``must be``."""
    element = item.kind.removesuffix("_array")
    if element == "bool":
        return "true or false"
    if element == "integer":
        return _integer_text(item)
    if element == "double":
        return bound_text(item) or ("a finite number" if item.finite else "a number")
    if item.choices:
        return f"one of {', '.join(item.choices)}"
    return "a string"


def constraint_text(item: Parameter) -> str:
    """The constraints of ``item`` as a ROS descriptor's ``additional_constraints`` shows them
    (``> 0 and < 1``, ``one of lockstep, realtime, fast``, ``each > 0``); empty if none."""
    element = item.kind.removesuffix("_array")
    if element == "integer":
        text = bound_text(item)
    elif element == "double":
        text = ", ".join(p for p in ("finite" if item.finite else "", bound_text(item)) if p)
    elif item.choices:
        text = f"one of {', '.join(item.choices)}"
    else:
        text = ""
    return f"each {text}" if text and item.is_array else text


def inclusive_bounds(item: Parameter) -> tuple[float, float] | None:
    """The closest inclusive range to the bounds of a number, for a ROS descriptor (whose
    ranges are inclusive): ``> 0`` becomes ``>= 5e-324``, the next float up. An open side is
    the largest finite number (or infinity for a parameter that need not be finite).
    ``None`` when the parameter has no bounds."""
    if item.minimum is None and item.maximum is None:
        return None
    if item.kind == "integer":
        lo = -2**63 if item.minimum is None else int(item.minimum)
        hi = 2**63 - 1 if item.maximum is None else int(item.maximum)
        return lo, hi
    far = math.inf if not item.finite else 1.7976931348623157e308
    lo = -far if item.minimum is None else float(item.minimum)
    hi = far if item.maximum is None else float(item.maximum)
    if item.exclusive_minimum:
        lo = math.nextafter(lo, math.inf)
    if item.exclusive_maximum:
        hi = math.nextafter(hi, -math.inf)
    return lo, hi


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _within(item: Parameter, value) -> bool:
    if item.minimum is not None:
        if value < item.minimum or (item.exclusive_minimum and value <= item.minimum):
            return False
    if item.maximum is not None:
        if value > item.maximum or (item.exclusive_maximum and value >= item.maximum):
            return False
    return True


def _check_item(item: Parameter, element: str, value, owner: str, index: int | None):
    """One scalar, or one item of an array; returns it normalized."""
    def refuse():
        fail(owner, item.name, value, f"must be {_item_rule(item)}", index=index)

    if element == "bool":
        if not isinstance(value, bool):
            refuse()
        return value
    if element == "integer":
        if isinstance(value, bool) or not isinstance(value, int) or not _within(item, value):
            refuse()
        return value
    if element == "double":
        if not _is_number(value) or (item.finite and not math.isfinite(value)):
            fail(owner, item.name, value,
                 "must be a finite number" if item.finite else "must be a number", index=index)
        if not _within(item, value):
            refuse()
        return float(value)
    if not isinstance(value, str):
        fail(owner, item.name, value, "must be a string", index=index)
    if item.choices and value not in item.choices:
        refuse()
    return value


_LIST_OF = {"bool": "a list of true/false values", "integer": "a list of integers",
            "double": "a list of numbers", "string": "a list of strings"}


def check_value(item: Parameter, value: Any, owner: str) -> Any:
    """``value`` checked against ``item`` and normalized, or a ``ParameterError``."""
    if not item.is_array:
        return _check_item(item, item.kind, value, owner, None)
    element = item.kind.removesuffix("_array")
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple)):
        fail(owner, item.name, value, f"must be {_LIST_OF[element]}")
    if element == "string":
        if not all(isinstance(v, str) for v in value):
            fail(owner, item.name, value, "must be a list of strings")
        value = [v for v in value if v]
    return [_check_item(item, element, v, owner, i) for i, v in enumerate(value, start=1)]


def check_values(schema: Sequence[Parameter], values: Mapping[str, Any],
                 owner: str) -> dict[str, Any]:
    """Every parameter of ``schema`` checked, missing ones at their defaults; unknown keys are
    refused. Parameters are checked in schema order; the first refusal is raised."""
    names = {item.name for item in schema}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ParameterError(owner, unknown[0], "unknown parameter")
    checked = {}
    for item in schema:
        value = values[item.name] if item.name in values else item.empty_default
        checked[item.name] = check_value(item, value, owner)
    return checked
