"""An outside client of a live /x graph, as a user's ros2cli session would be: a slow reliable
subscriber on sensor and tuning, a parameter set on the rig (to the value it has), a refused
parameter set on the controller, and parameter reads of the estimator (service calls). Prints
one JSON line at the end with what it saw and what it was answered.

    python outside_client.py --delay-s 0.001 --duration-s 60
"""
import argparse
import json
import signal
import time

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy

from nanopos_common.qos import LATCHED
from nanopos_interfaces.msg import ControllerTuning, SensorBlock


def _double(name, value):
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--delay-s", type=float, default=0.001, help="per sensor message")
    parser.add_argument("--duration-s", type=float, default=60.0)
    args = parser.parse_args()
    stop = {"now": False}
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("outside_client")
    seen = {"sensor": 0, "tuning": 0}
    answers = {}

    def on_sensor(msg):
        seen["sensor"] += 1
        time.sleep(args.delay_s)

    def on_tuning(msg):
        seen["tuning"] += 1

    # a plain reliable reader, as ros2 topic echo would make one: depth 10
    node.create_subscription(SensorBlock, "/x/sensor", on_sensor,
                             QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(ControllerTuning, "/x/tuning", on_tuning, LATCHED)
    calls = [
        ("rig_set", node.create_client(SetParameters, "/x/rig/set_parameters"),
         SetParameters.Request(parameters=[_double("lockstep_timeout_s", 5.0)])),
        ("controller_set_refused",
         node.create_client(SetParameters, "/x/controller/set_parameters"),
         SetParameters.Request(parameters=[_double("min_retune_interval_s", -1.0)])),
        ("estimator_get", node.create_client(GetParameters, "/x/estimator/get_parameters"),
         GetParameters.Request(names=["method"])),
    ]
    futures = {}
    end = time.monotonic() + args.duration_s
    while not stop["now"] and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        for name, client, request in calls:
            if name not in futures and client.service_is_ready():
                futures[name] = client.call_async(request)
            future = futures.get(name)
            if future is not None and future.done() and name not in answers:
                result = future.result()
                if hasattr(result, "results"):
                    answers[name] = [(r.successful, r.reason) for r in result.results]
                else:
                    answers[name] = [v.string_value for v in result.values]
    print(json.dumps({"seen": seen, "answers": answers}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
