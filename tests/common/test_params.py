"""Every node's schema declared on a real rclpy node (in this process): the descriptors carry
the bounds, the choices and read_only; a bad start-up value from a parameters file is the
validator's one-line error; a refused change carries a reason and leaves the old value."""
import math

import pytest
import yaml

rclpy = pytest.importorskip("rclpy")

from rclpy.parameter import Parameter as RosParameter  # noqa: E402

from nanopos_bringup.recorder_node import RECORDER_PARAMETERS, _validate  # noqa: E402
from nanopos_common.checks import constraint_text, inclusive_bounds  # noqa: E402
from nanopos_common.params import declare_schema  # noqa: E402
from nanopos_controller.controller_settings import (  # noqa: E402
    CONTROLLER_PARAMETERS,
    controller_settings,
)
from nanopos_controller.supervisor_settings import (  # noqa: E402
    SUPERVISOR_PARAMETERS,
    supervisor_settings,
)
from nanopos_estimator.estimator_settings import (  # noqa: E402
    ESTIMATOR_PARAMETERS,
    estimator_settings,
)
from nanopos_rig.rig_settings import RIG_PARAMETERS, rig_settings  # noqa: E402

SCHEMAS = {"rig": (RIG_PARAMETERS, rig_settings),
           "estimator": (ESTIMATOR_PARAMETERS, estimator_settings),
           "controller": (CONTROLLER_PARAMETERS, controller_settings),
           "supervisor": (SUPERVISOR_PARAMETERS, supervisor_settings),
           "recorder": (RECORDER_PARAMETERS, _validate)}
VALID = {"recorder": {"output_dir": "/tmp/nanopos-test-recording"}}   # no default for it


@pytest.fixture
def make_node(tmp_path):
    """``make_node(params)``: an rclpy node whose start-up values come from a parameters
    file holding ``params``, as ``--params-file`` gives them; rclpy shut down afterwards."""
    contexts, nodes = [], []

    def make(params):
        args = []
        if params:   # rcl refuses a file with an empty ros__parameters
            path = tmp_path / f"params{len(contexts)}.yaml"
            path.write_text(yaml.safe_dump({"/**": {"ros__parameters": params}}))
            args = ["--ros-args", "--params-file", str(path)]
        context = rclpy.Context()
        rclpy.init(args=args, context=context)
        contexts.append(context)
        node = rclpy.create_node("schema_test", context=context)
        nodes.append(node)
        return node

    yield make
    for node in nodes:
        node.destroy_node()
    for context in contexts:
        rclpy.shutdown(context=context)


@pytest.mark.parametrize("name", sorted(SCHEMAS))
def test_descriptors_carry_bounds_choices_and_read_only(make_node, name):
    schema, validate = SCHEMAS[name]
    node = make_node(VALID.get(name, {}))
    declare_schema(node, schema, validate)
    for item in schema:
        descriptor = node.describe_parameter(item.name)
        assert descriptor.read_only == item.read_only, item.name
        assert descriptor.description == item.description
        assert descriptor.additional_constraints == constraint_text(item)
        bounds = inclusive_bounds(item)
        if bounds is not None and item.kind == "double":
            (span,) = descriptor.floating_point_range
            assert (span.from_value, span.to_value) == bounds, item.name
        elif bounds is not None and item.kind == "integer":
            (span,) = descriptor.integer_range
            assert (span.from_value, span.to_value) == bounds, item.name
        else:
            assert not descriptor.floating_point_range and not descriptor.integer_range
        for choice in item.choices:
            assert choice in descriptor.additional_constraints


def test_rig_descriptors_as_ros2_param_describe_shows_them(make_node):
    node = make_node({})
    declare_schema(node, RIG_PARAMETERS, rig_settings)
    rate = node.describe_parameter("sample_rate_hz")
    assert rate.read_only
    assert (rate.floating_point_range[0].from_value,
            rate.floating_point_range[0].to_value) == (1e3, 1e6)
    # an exclusive bound: the closest inclusive one in the range, the exact one in words
    timeout = node.describe_parameter("lockstep_timeout_s")
    assert not timeout.read_only
    assert timeout.floating_point_range[0].from_value == math.nextafter(0.0, 1.0)
    assert timeout.additional_constraints == "finite, > 0"
    block = node.describe_parameter("block_size")
    assert (block.integer_range[0].from_value, block.integer_range[0].to_value) == (1, 100000)
    pacing = node.describe_parameter("pacing")
    assert pacing.additional_constraints == "one of lockstep, realtime, fast"
    assert node.describe_parameter("mode_zeta").additional_constraints == \
        "each finite, > 0 and < 1"


@pytest.mark.parametrize("name, params, message", [
    # refused by rclpy's range first, reported as the validator reports it
    ("rig", {"sample_rate_hz": -1.0},
     "rig parameter sample_rate_hz: must be >= 1000 and <= 1e+06, got -1.0"),
    ("rig", {"block_size": 0}, "rig parameter block_size: must be an integer in 1..100000, "
                               "got 0"),
    ("rig", {"lockstep_timeout_s": 0.0}, "rig parameter lockstep_timeout_s: must be > 0, "
                                         "got 0.0"),
    # the wrong type: rclpy's type check first
    ("rig", {"block_size": 2.5}, "rig parameter block_size: must be an integer in 1..100000, "
                                 "got 2.5"),
    ("rig", {"sample_rate_hz": 50000},
     "parameter sample_rate_hz: must be of type double (write 50000.0), got 50000"),
    # within rclpy's range (its edges are inclusive, to a tolerance): the validator refuses
    ("controller", {"max_zeta": 1.0}, "controller parameter max_zeta: must be > 0 and < 1, "
                                      "got 1.0"),
    ("estimator", {"sample_rate_hz": -30000.0}, "estimator parameter sample_rate_hz: must be "
                                                "> 0, got -30000.0"),
    ("supervisor", {"observer_weight": 2.0}, "supervisor parameter observer_weight: must be "
                                             "> 0 and <= 1, got 2.0"),
    ("recorder", {"output_dir": "/tmp/x", "discover": "yes"},
     "recorder parameter discover: must be true or false, got 'yes'"),
    # no range involved: a rule across parameters
    ("rig", {"dac_min_v": 5.0, "dac_max_v": -5.0},
     "rig parameter dac_min_v/dac_max_v: must have min < max, got [5.0, -5.0]"),
])
def test_a_bad_params_file_value_is_the_one_line_error(make_node, name, params, message):
    schema, validate = SCHEMAS[name]
    node = make_node(params)
    with pytest.raises(ValueError) as err:
        declare_schema(node, schema, validate)
    assert str(err.value) == message


def test_rig_refusals_at_set_time_carry_a_reason(make_node):
    node = make_node({})
    declare_schema(node, RIG_PARAMETERS, rig_settings)
    frozen = node.set_parameters([RosParameter("seed", value=3)])[0]
    assert not frozen.successful and "read-only" in frozen.reason and "seed" in frozen.reason
    out_of_range = node.set_parameters([RosParameter("lockstep_timeout_s", value=-1.0)])[0]
    assert not out_of_range.successful and "lockstep_timeout_s" in out_of_range.reason
    warp = node.set_parameters([RosParameter("pacing", value="warp")])[0]
    assert not warp.successful
    assert warp.reason == ("rig parameter pacing: must be one of lockstep, realtime, fast, "
                           "got 'warp'")
    assert node.get_parameter("pacing").value == "lockstep"
    assert node.get_parameter("lockstep_timeout_s").value == 5.0
    assert node.set_parameters([RosParameter("lockstep_timeout_s", value=2.0)])[0].successful


def test_controller_refusals_at_set_time_carry_a_reason(make_node):
    node = make_node({})
    declare_schema(node, CONTROLLER_PARAMETERS, controller_settings)
    crossed = node.set_parameters([RosParameter("min_frequency_hz", value=6000.0)])[0]
    assert not crossed.successful
    assert crossed.reason == ("controller parameter min_frequency_hz/max_frequency_hz: must "
                              "have low < high, got [6000.0, 5000.0]")
    zero = node.set_parameters([RosParameter("sample_rate_hz", value=0.0)])[0]
    assert not zero.successful and "sample_rate_hz" in zero.reason
    edge = node.set_parameters([RosParameter("max_zeta", value=1.0)])[0]
    assert not edge.successful and "max_zeta: must be > 0 and < 1" in edge.reason
    assert node.get_parameter("max_zeta").value == 0.3


def test_read_only_named_by_the_node_still_holds(make_node):
    """Nodes may still pass ``read_only``: the descriptor takes it."""
    node = make_node({})
    declare_schema(node, ESTIMATOR_PARAMETERS, estimator_settings, read_only=["method"])
    assert node.describe_parameter("method").read_only
    assert not node.describe_parameter("settings").read_only
    refused = node.set_parameters([RosParameter("method", value="rls")])[0]
    assert not refused.successful and "read-only" in refused.reason
