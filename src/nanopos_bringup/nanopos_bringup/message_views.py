"""Generic views of ROS messages (rclpy objects or mcap_ros2 decoded ones) for inspection:
nested dicts, YAML text, field paths, array summaries and CSV rows (``nanopos topic echo``).

A type's class by its name is ``message_types.message_class``.
"""
from __future__ import annotations

import array
import math
from typing import Any

import numpy as np
import yaml

__all__ = ["to_plain", "to_yaml", "select_field", "summarise_arrays", "flatten"]


def _fields(message) -> list[str]:
    if hasattr(message, "get_fields_and_field_types"):
        return list(message.get_fields_and_field_types())
    if hasattr(message, "__slots__"):
        return [s.lstrip("_") for s in message.__slots__]
    return [k for k in vars(message) if not k.startswith("_")]


def to_plain(value: Any) -> Any:
    """Nested dicts/lists of plain numbers and strings."""
    if isinstance(value, (bool, int, float, str)) or value is None:
        return value
    if isinstance(value, bytes):
        return list(value)
    if isinstance(value, (list, tuple, array.array, np.ndarray)):
        return [to_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return {name: to_plain(getattr(value, name)) for name in _fields(value)}


def summarise_arrays(plain: Any) -> Any:
    """Numeric lists replaced by ``{length, min, max, mean}`` (``echo --no-arr``)."""
    if isinstance(plain, dict):
        return {k: summarise_arrays(v) for k, v in plain.items()}
    if isinstance(plain, list) and plain and all(isinstance(v, (int, float)) and
                                                 not isinstance(v, bool) for v in plain):
        values = np.asarray(plain, float)
        return {"length": len(plain), "min": float(values.min()), "max": float(values.max()),
                "mean": float(values.mean())}
    if isinstance(plain, list):
        return [summarise_arrays(v) for v in plain]
    return plain


def select_field(plain: Any, path: str) -> Any:
    """The value at ``a.b.c`` (list indices allowed: ``status.0.name``)."""
    value = plain
    for part in path.split("."):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        else:
            raise ValueError(f"field {path!r}: no {part!r} here")
    return value


def to_yaml(plain: Any) -> str:
    return yaml.safe_dump(plain, sort_keys=False, default_flow_style=None, width=100).rstrip()


def flatten(plain: Any, prefix: str = "") -> dict[str, Any]:
    """``{"a.b": value}`` for CSV; lists are joined with spaces."""
    if isinstance(plain, dict):
        out = {}
        for key, value in plain.items():
            out.update(flatten(value, f"{prefix}{key}."))
        return out
    if isinstance(plain, list):
        return {prefix.rstrip("."): " ".join(_scalar(v) for v in plain)}
    return {prefix.rstrip("."): _scalar(plain)}


def _scalar(value) -> str:
    if isinstance(value, float) and math.isfinite(value):
        return repr(value)
    return str(value)
