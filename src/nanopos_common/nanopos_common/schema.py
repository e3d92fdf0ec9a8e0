"""A node parameter as the schemas of every node declare it (pure: no rclpy)."""
from __future__ import annotations

import dataclasses
from typing import Any

__all__ = ["Parameter"]


@dataclasses.dataclass(frozen=True)
class Parameter:
    """``default`` fixes the type; a one-element list of an empty value means an empty list of
    that element type (``[""]`` strings, ``[0.0]`` floats)."""

    name: str
    default: Any
    description: str
