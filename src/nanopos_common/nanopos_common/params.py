"""Declaring a node's parameters from a schema and validating every change.

A schema is a sequence of objects with ``name``, ``default`` and ``description``. The type of
each parameter is that of its default (a list of floats/strings/ints for arrays, where a list
holding one empty value only fixes the element type). A change is accepted only when the whole
mapping, with the change applied, passes ``validate``; a refusal carries ``validate``'s one-line
reason, and the node keeps its old value.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter

__all__ = ["declare_schema", "parameter_values"]


def _type_of(default: Any) -> Parameter.Type:
    if isinstance(default, bool):
        return Parameter.Type.BOOL
    if isinstance(default, int):
        return Parameter.Type.INTEGER
    if isinstance(default, float):
        return Parameter.Type.DOUBLE
    if isinstance(default, str):
        return Parameter.Type.STRING
    element = default[0]
    if isinstance(element, str):
        return Parameter.Type.STRING_ARRAY
    if isinstance(element, bool):
        return Parameter.Type.BOOL_ARRAY
    if isinstance(element, int):
        return Parameter.Type.INTEGER_ARRAY
    return Parameter.Type.DOUBLE_ARRAY


def _empty_default(default: Any) -> Any:
    """``[""]`` / ``[0.0]`` in a schema mean an empty list of that element type."""
    if isinstance(default, list) and len(default) == 1 and not default[0]:
        return []
    return default


def declare_schema(node: Node, schema: Sequence, validate: Callable[[Mapping[str, Any]], Any],
                   *, read_only: Sequence[str] = ()) -> Mapping[str, Any]:
    """Declare every parameter of ``schema``; return the validated start-up values.

    ``validate(values)`` raises ``ValueError`` with a one-line reason. Parameters in
    ``read_only`` may not change once the node runs.
    """
    for item in schema:
        kind = _type_of(item.default)
        descriptor = ParameterDescriptor(description=item.description, type=kind.value,
                                         read_only=False)
        default = _empty_default(item.default)
        # an empty list carries no element type: declare by type, unset means empty
        node.declare_parameter(item.name, kind if default == [] else default, descriptor)
    values = parameter_values(node, schema)
    validate(values)
    frozen = frozenset(read_only)

    def on_set(parameters):
        changed = dict(parameter_values(node, schema))
        for parameter in parameters:
            if parameter.name in frozen:
                return SetParametersResult(successful=False,
                                           reason=f"{parameter.name} is read-only while running")
            changed[parameter.name] = _plain(parameter.value)
        try:
            validate(changed)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def _plain(value):
    if isinstance(value, (str, bytes)):
        return value
    if isinstance(value, (list, tuple)) or hasattr(value, "tolist"):
        return list(value)
    return value


def parameter_values(node: Node, schema: Sequence) -> dict[str, Any]:
    """The current values of the schema's parameters as plain Python values."""
    values = {}
    for item in schema:
        try:
            value = node.get_parameter(item.name).value
        except ParameterUninitializedException:
            value = None
        values[item.name] = [] if value is None else _plain(value)
    return values
