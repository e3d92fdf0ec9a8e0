"""A stand-in lockstep peer for the graph tests: answers every sensor block of /x with a
ParameterEstimate, and, when that estimate is marked converged, with a ControllerTuning of
the open-loop law (k_ff). It logs every block it saw as JSON lines to --log.

    python standin_peer.py --converge-at 10 --k-ff 0.5 --delay-s 0.005 --stop-after 0 --log F
"""
import argparse
import json
import time

import rclpy
from rclpy.executors import ExternalShutdownException

from nanopos_common.qos import BLOCKS, EVENTS, LATCHED
from nanopos_interfaces.msg import ControllerTuning, ParameterEstimate, SensorBlock


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--converge-at", type=int, default=-1)
    parser.add_argument("--k-ff", type=float, default=1.0)
    parser.add_argument("--delay-s", type=float, default=0.0)
    parser.add_argument("--stop-after", type=int, default=0, help="stop answering after block N")
    parser.add_argument("--log", required=True)
    args = parser.parse_args()
    rclpy.init()
    node = rclpy.create_node("standin", namespace="/x")
    estimates = node.create_publisher(ParameterEstimate, "estimate", EVENTS)
    tunings = node.create_publisher(ControllerTuning, "tuning", LATCHED)
    log = open(args.log, "w")

    def on_block(msg: SensorBlock):
        log.write(json.dumps({"block": msg.block, "first_sample": msg.first_sample,
                              "u": list(msg.actuator_v), "r": list(msg.reference)}) + "\n")
        log.flush()
        if args.stop_after and msg.block > args.stop_after:
            return
        time.sleep(args.delay_s)
        converged = msg.block == args.converge_at
        estimates.publish(ParameterEstimate(block=msg.block, method="standin",
                                            converged=converged))
        if converged:
            tunings.publish(ControllerTuning(block=msg.block, scheme="open_loop", accepted=True,
                                             names=["k_ff"], values=[args.k_ff]))

    node.create_subscription(SensorBlock, "sensor", on_block, BLOCKS)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        log.close()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
