"""Declaring a node's parameters from a schema and validating every change.

A schema is a sequence of ``schema.Parameter``. Each is declared with a descriptor built from
the same declaration the validator reads (``parameter_descriptor``): its type, ``read_only``,
its bounds as ``floating_point_range`` / ``integer_range`` and its constraints in words in
``additional_constraints`` (``ros2 param describe`` shows them all). ROS ranges are inclusive:
an exclusive bound (``> 0``) is declared as the closest inclusive one (``>= 5e-324``) and
stated exactly in ``additional_constraints``; the validator checks it exactly.

rclpy enforces the descriptor itself. At declare time it refuses a value of the wrong type or
out of range from a parameters file with its own exception; ``declare_schema`` turns that into
the validator's one-line ``ValueError`` for that value. At set time its refusal (``Trying to
set a read-only parameter``, ``out of range``) is the answer. A change it lets through is
accepted only when the whole mapping, with the change applied, passes ``validate``; a refusal
carries ``validate``'s one-line reason, and the node keeps its old value.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping, Sequence

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from .checks import constraint_text, inclusive_bounds
from .schema import Parameter as SchemaParameter

__all__ = ["declare_schema", "parameter_values", "parameter_descriptor"]

_TYPES = {"bool": Parameter.Type.BOOL, "integer": Parameter.Type.INTEGER,
          "double": Parameter.Type.DOUBLE, "string": Parameter.Type.STRING,
          "bool_array": Parameter.Type.BOOL_ARRAY,
          "integer_array": Parameter.Type.INTEGER_ARRAY,
          "double_array": Parameter.Type.DOUBLE_ARRAY,
          "string_array": Parameter.Type.STRING_ARRAY}


def parameter_descriptor(item: SchemaParameter, *, read_only: bool = False) -> ParameterDescriptor:
    """The ROS descriptor of one schema parameter (``read_only`` forces it read-only)."""
    descriptor = ParameterDescriptor(description=item.description,
                                     type=_TYPES[item.kind].value,
                                     read_only=item.read_only or read_only,
                                     additional_constraints=constraint_text(item))
    bounds = inclusive_bounds(item)
    if bounds is not None and item.kind == "integer":
        descriptor.integer_range = [IntegerRange(from_value=bounds[0], to_value=bounds[1],
                                                 step=0)]
    elif bounds is not None and item.kind == "double":
        descriptor.floating_point_range = [FloatingPointRange(
            from_value=bounds[0], to_value=bounds[1], step=0.0)]
    return descriptor


def declare_schema(node: Node, schema: Sequence[SchemaParameter],
                   validate: Callable[[Mapping[str, Any]], Any], *,
                   read_only: Sequence[str] = ()) -> Mapping[str, Any]:
    """Declare every parameter of ``schema``; return the validated start-up values.

    ``validate(values)`` raises ``ValueError`` with a one-line reason. A parameter is read-only
    when its schema says so or it is named in ``read_only``.
    """
    also_read_only = frozenset(read_only)
    for item in schema:
        descriptor = parameter_descriptor(item, read_only=item.name in also_read_only)
        default = item.empty_default
        try:
            # an empty list carries no element type: declare by type, unset means empty
            node.declare_parameter(item.name, _TYPES[item.kind] if default == [] else default,
                                   descriptor)
        except (InvalidParameterValueException, InvalidParameterTypeException) as err:
            raise _declare_error(node, item, validate, err) from None
    values = parameter_values(node, schema)
    validate(values)

    def on_set(parameters):
        changed = dict(parameter_values(node, schema))
        for parameter in parameters:
            changed[parameter.name] = _plain(parameter.value)
        try:
            validate(changed)
        except ValueError as err:
            return SetParametersResult(successful=False, reason=str(err))
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    return values


def _declare_error(node: Node, item: SchemaParameter, validate, err: Exception) -> ValueError:
    """Rclpy refused the start-up value of ``item`` (a parameters file or ``-p``): the
    validator's reason for that value, so that it reads as every other refusal."""
    # rclpy keeps the start-up values it was given in this mapping; it has no public getter
    override = getattr(node, "_parameter_overrides", {}).get(item.name)
    if override is not None:
        value = _plain(override.value)
        try:
            validate({item.name: value})
        except ValueError as mine:
            if getattr(mine, "key", item.name) == item.name:
                return mine
        hint = ""
        if item.kind == "double" and isinstance(value, int) and not isinstance(value, bool):
            hint = f" (write {float(value)!r})"   # ROS takes no integer for a double
        return ValueError(f"parameter {item.name}: must be of type {item.kind}{hint}, "
                          f"got {value!r}")
    return ValueError(f"parameter {item.name}: {err}")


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
