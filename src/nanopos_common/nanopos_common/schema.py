"""A node parameter as the schemas of every node declare it (pure: no rclpy).

One declaration carries everything the validator (``checks.check_values``) and the ROS
descriptor (``params.declare_schema``) need: the type (that of the default), the bounds, the
choices and whether the parameter may change while the node runs. Each node's settings module
lists its parameters once and keeps only the rules that involve more than one of them.
"""
from __future__ import annotations

import dataclasses
from typing import Any

__all__ = ["Parameter", "DEFAULT_SAMPLE_RATE_HZ", "KINDS"]

DEFAULT_SAMPLE_RATE_HZ = 30000.0
"""The rig's sample rate unless a scenario or a parameters file says otherwise: the 30 kHz of
seed 000, Sec. II. Every schema that takes a sample rate defaults to it."""

KINDS = ("bool", "integer", "double", "string",
         "bool_array", "integer_array", "double_array", "string_array")
"""The ROS parameter types a schema can declare, named as in ``rcl_interfaces/ParameterType``."""


def _kind_of(default: Any) -> str:
    if isinstance(default, bool):
        return "bool"
    if isinstance(default, int):
        return "integer"
    if isinstance(default, float):
        return "double"
    if isinstance(default, str):
        return "string"
    if isinstance(default, (list, tuple)) and default:
        return f"{_kind_of(default[0])}_array"
    raise TypeError(f"a parameter default fixes its type: give a bool, int, float, str or a "
                    f"non-empty list of one of them, got {default!r}")


@dataclasses.dataclass(frozen=True)
class Parameter:
    """One parameter of a node.

    ``default`` fixes the type; a one-element list of an empty value means an empty list of
    that element type (``[""]`` strings, ``[0.0]`` floats).

    Bounds (``minimum``, ``maximum``) apply to numbers and, for arrays, to every item; they are
    inclusive unless ``exclusive_minimum`` / ``exclusive_maximum`` is set (``minimum=0,
    exclusive_minimum=True`` reads ``> 0``). Integer bounds are always inclusive. Floats (and
    float items) must be finite unless ``finite=False``. ``choices`` lists the allowed strings
    (for a string array: the allowed items). ``read_only`` parameters are fixed once the node
    runs.
    """

    name: str
    default: Any
    description: str
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    exclusive_maximum: bool = False
    finite: bool = True
    choices: tuple[str, ...] = ()
    read_only: bool = False

    def __post_init__(self):
        kind = self.kind
        numeric = kind.split("_")[0] in ("integer", "double")
        bounded = self.minimum is not None or self.maximum is not None
        if bounded and not numeric:
            raise TypeError(f"parameter {self.name}: bounds need a number, not a {kind}")
        if (self.exclusive_minimum and self.minimum is None) or \
                (self.exclusive_maximum and self.maximum is None):
            raise TypeError(f"parameter {self.name}: an exclusive bound needs its bound")
        if kind.startswith("integer") and (self.exclusive_minimum or self.exclusive_maximum):
            raise TypeError(f"parameter {self.name}: integer bounds are inclusive (write "
                            f"minimum=1 for > 0)")
        if None not in (self.minimum, self.maximum) and not self.minimum <= self.maximum:
            raise ValueError(f"parameter {self.name}: minimum {self.minimum} above maximum "
                             f"{self.maximum}")
        if self.choices and not kind.startswith("string"):
            raise TypeError(f"parameter {self.name}: choices need a string, not a {kind}")
        object.__setattr__(self, "choices", tuple(self.choices))

    @property
    def kind(self) -> str:
        """The parameter's type, one of ``KINDS``."""
        return _kind_of(self.default)

    @property
    def is_array(self) -> bool:
        return self.kind.endswith("_array")

    @property
    def empty_default(self) -> Any:
        """The default as a value: ``[""]`` / ``[0.0]`` are empty lists of that type."""
        default = self.default
        if isinstance(default, (list, tuple)):
            return [] if len(default) == 1 and not default[0] else list(default)
        return default
