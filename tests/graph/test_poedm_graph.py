"""poedm.yaml end to end in lockstep: rig, estimator (delta_rls), controller (anf) and the
POEDM supervisor as processes. The recorded modes, tunings and samples equal the in-process
pipeline's, and the notch ends within 2 Hz of the new resonance."""
import math
import os

import numpy as np
import pytest

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import launch
from nanopos_bringup.pipeline import run_pipeline
from nanopos_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(300)]


def test_poedm_lockstep_recording_equals_the_pipeline(tmp_path):
    scenario = load_scenario("poedm").with_duration(7.6)
    summary = launch(scenario, run_dir=tmp_path / "run", domain_id=50 + os.getpid() % 10,
                     out=None)
    assert summary.ok, summary.format()
    expected = run_pipeline(scenario, "/x")
    np.testing.assert_array_equal(summary.axes["/x"].sensor_v, expected.sensor_v)
    modes = [(m.block, m.mode) for _, _, _, m in BagReader(summary.bag_dir).messages(["/x/mode"])
             if m.reason]
    assert modes == [(b, d.mode) for b, d in expected.modes if d.reason]
    assert modes[-1][1] == 0
    tunings = [m for _, _, _, m in BagReader(summary.bag_dir).messages(["/x/tuning"])
               if m.accepted]
    assert abs(tunings[-1].values[2] / (2 * math.pi) - 40.0) <= 2.0


def test_identify_service_switches_the_supervisor_at_the_next_block(processes, ros_env,
                                                                    monkeypatch):
    """A supervisor process, asked by ``~/identify`` as ``ros2 service call`` asks it, answers
    the next sensor block with open-loop identification, and refuses a second request while
    it identifies."""
    import time

    import rclpy
    from rclpy.node import Node
    from std_srvs.srv import Trigger

    from nanopos_common.qos import BLOCKS, LATCHED
    from nanopos_interfaces.msg import SensorBlock, SupervisorMode

    processes.node("nanopos_controller", "supervisor", "-r", "__ns:=/x", "-p",
                   "wait_for_estimate:=false", "-p", "min_closed_loop_s:=10.0")
    for key in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv(key, ros_env[key])
    rclpy.init()
    try:
        node = Node("identify_test")
        modes = []
        node.create_subscription(SupervisorMode, "/x/mode", modes.append, LATCHED)
        sensor = node.create_publisher(SensorBlock, "/x/sensor", BLOCKS)
        client = node.create_client(Trigger, "/x/supervisor/identify")
        assert client.wait_for_service(timeout_sec=120.0)

        def call() -> Trigger.Response:
            future = client.call_async(Trigger.Request())
            rclpy.spin_until_future_complete(node, future, timeout_sec=30.0)
            return future.result()

        def answer(block: int) -> SupervisorMode:
            deadline = time.monotonic() + 60.0
            while sensor.get_subscription_count() == 0 and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            sensor.publish(SensorBlock(block=block, first_sample=10 * block,
                                       sample_time_s=1e-4, reference=[0.5] * 10,
                                       actuator_v=[0.5] * 10, sensor_v=[0.5] * 10))
            while not any(m.block == block for m in modes) and time.monotonic() < deadline:
                rclpy.spin_once(node, timeout_sec=0.05)
            return next(m for m in modes if m.block == block)

        assert answer(0).mode == 0
        first = call()
        assert first.success and "next block" in first.message
        switched = answer(1)
        assert switched.mode == 1 and "identification requested" in switched.reason
        second = call()
        assert not second.success and "running" in second.message
        node.destroy_node()
    finally:
        rclpy.shutdown()
