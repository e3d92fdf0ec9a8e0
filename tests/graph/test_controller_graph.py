"""The controller node as a process: bad parameters refused at start-up in one line, a
converged estimate answered (accepted, or refused with the reason when it is not finite), the
``~/retune`` service, and runtime parameter refusals."""
import subprocess

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.timeout(120)]

PUBLISH_AND_LISTEN = """
import math, sys, time, rclpy
from std_srvs.srv import Trigger
from nanopos_common.qos import EVENTS, LATCHED
from nanopos_interfaces.msg import ControllerTuning, ParameterEstimate
rclpy.init()
node = rclpy.create_node("fake_estimator", namespace="/x")
pub = node.create_publisher(ParameterEstimate, "estimate", EVENTS)
answers = []
node.create_subscription(ControllerTuning, "tuning", answers.append, LATCHED)
client = node.create_client(Trigger, "/x/controller/retune")
assert client.wait_for_service(timeout_sec=30)
future = client.call_async(Trigger.Request())
rclpy.spin_until_future_complete(node, future, timeout_sec=10)
print("retune-before:", future.result().success, future.result().message)
deadline = time.monotonic() + 20
while node.count_subscribers("/x/estimate") == 0 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
for block, omega in ((4, 2 * math.pi * 716.2), (9, float("nan"))):
    msg = ParameterEstimate(block=block, method="fake", converged=True, omega_n_rad_s=omega,
                            sigma=3200.0, zeta=0.011)
    msg.header.stamp.nanosec = block * 1000000
    pub.publish(msg)
    pub.publish(ParameterEstimate(block=block + 1, method="fake", converged=False))
deadline = time.monotonic() + 20
while len(answers) < 2 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.1)
for a in answers:
    print("answer:", a.block, a.accepted, a.scheme, a.reason, len(a.values), a.estimate.block)
future = client.call_async(Trigger.Request())
rclpy.spin_until_future_complete(node, future, timeout_sec=10)
print("retune-after:", future.result().success, future.result().message)
"""


def test_bad_controller_parameter_is_one_line(processes):
    proc = processes.node("nanopos_controller", "controller", "-p", "scheme:=pid")
    out, _ = proc.communicate(timeout=60)
    assert proc.returncode == 2
    errors = [line for line in out.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "scheme" in errors[0] and "Traceback" not in out


def test_controller_answers_converged_estimates(processes, python):
    processes.node("nanopos_controller", "controller", "-r", "__ns:=/x")
    done = subprocess.run([python, "-c", PUBLISH_AND_LISTEN], env=processes.env,
                          capture_output=True, text=True, timeout=90)
    out = done.stdout + done.stderr
    assert "retune-before: False no converged estimate yet" in out
    answers = [line for line in out.splitlines() if line.startswith("answer:")]
    assert len(answers) == 2, out        # one per converged estimate, none for the others
    assert answers[0].startswith("answer: 4 True irc retuned from f1 716.2 Hz")
    assert answers[0].endswith(" 6 4")
    assert answers[1].startswith("answer: 9 False irc estimate refused: omega_n_rad_s = nan")
    # the last converged estimate was the NaN one: retune on demand refuses it too
    assert "retune-after: False estimate refused" in out
