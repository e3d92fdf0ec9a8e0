"""ROS 2 message types by name: ``pkg/msg/Type`` (or ``pkg/Type``) to its rclpy class.

The recorder, the replay, the bridge and ``nanopos topic`` subscribe and publish by the type
names a graph or a recording gives; this is the one place that imports a class from its name.
The definition text of a type (what a recording stores as its schema) is
``message_definitions``; the views of a message for inspection are ``message_views``.
"""
from __future__ import annotations

import importlib

__all__ = ["message_class"]


def message_class(type_name: str):
    """``pkg/msg/Type`` (or ``pkg/Type``) to its rclpy class.

    Raises
    ------
    ValueError
        Not a type name, or a type that cannot be imported (the workspace not sourced).
    """
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3:
        raise ValueError(f"not a message type: {type_name!r}")
    try:
        return getattr(importlib.import_module(f"{parts[0]}.{parts[1]}"), parts[2])
    except (ImportError, AttributeError):
        raise ValueError(f"message type {type_name!r} cannot be imported (is the workspace "
                         "sourced?)") from None
