"""``nanopos node list`` and ``nanopos param get | set``: the ROS 2 graph tools, on rclpy."""
from __future__ import annotations

import sys
import time

import rclpy
import yaml
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

__all__ = ["list_nodes", "get_parameter", "set_parameter"]

DISCOVERY_WAIT_S = 1.0
SERVICE_WAIT_S = 5.0


def _node(name: str):
    node = rclpy.create_node(name, start_parameter_services=False)
    deadline = time.monotonic() + DISCOVERY_WAIT_S
    while time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.05)
    return node


def list_nodes(out=sys.stdout, wait_s: float = 5.0) -> int:
    """Print every node's full name; waits up to ``wait_s`` for discovery to find one."""
    node = _node("nanopos_node_list")
    try:
        deadline = time.monotonic() + wait_s
        while True:
            names = sorted(f"{ns.rstrip('/')}/{name}"
                           for name, ns in node.get_node_names_and_namespaces()
                           if name != "nanopos_node_list")
            if names or time.monotonic() > deadline:
                break
            rclpy.spin_once(node, timeout_sec=0.1)
        for name in names:
            print(name, file=out)
    finally:
        node.destroy_node()
    return 0


def _call(node, service_type, service: str, request):
    client = node.create_client(service_type, service)
    if not client.wait_for_service(timeout_sec=SERVICE_WAIT_S):
        raise ValueError(f"node not found (no service {service})")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=SERVICE_WAIT_S)
    if future.result() is None:
        raise ValueError(f"{service} did not answer")
    return future.result()


def get_parameter(node_name: str, name: str, out=sys.stdout) -> int:
    node = _node("nanopos_param_get")
    try:
        result = _call(node, GetParameters, f"{node_name}/get_parameters",
                       GetParameters.Request(names=[name]))
        value = result.values[0]
        if value.type == ParameterType.PARAMETER_NOT_SET:
            print(f"Parameter not set: {name}", file=sys.stderr)
            return 1
        print(f"Parameter value is: {parameter_value_to_python(value)}", file=out)
        return 0
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()


def set_parameter(node_name: str, name: str, text: str, out=sys.stdout) -> int:
    node = _node("nanopos_param_set")
    try:
        value = yaml.safe_load(text)
        result = _call(node, SetParameters, f"{node_name}/set_parameters", SetParameters.Request(
            parameters=[Parameter(name, value=value).to_parameter_msg()]))
        outcome = result.results[0]
        if outcome.successful:
            print("Set parameter successful", file=out)
            return 0
        print(f"Setting parameter failed: {outcome.reason}", file=sys.stderr)
        return 1
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    finally:
        node.destroy_node()
