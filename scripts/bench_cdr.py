#!/usr/bin/env python3
"""What a per-block message costs a node in Python: rclpy's conversion against CDR bytes.

Usage: ``scripts/bench_cdr.py [--number 20000] [--repeats 5]``. For the sensor block (30
samples, as the default scenario's), the estimate and the mode, prints the best of the
repeats in microseconds a message: rclpy's ``deserialize_message`` (what a typed subscription
adds to a raw take: the bytes turned into Python objects) and ``serialize_message`` (what a
typed ``publish`` adds: the objects turned back into C and serialised), beside
``nanopos_common.cdr``'s reader and writer, which the graph's nodes use. The ratio is rclpy's
time over cdr's, measured in the same run. Figures, not a test (docs/performance.md).
"""
from __future__ import annotations

import argparse
import array
import timeit

import bootstrap  # noqa: F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402
from bench_graph import load, machine  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from nanopos_common import cdr  # noqa: E402
from nanopos_interfaces.msg import ParameterEstimate, SensorBlock, SupervisorMode  # noqa: E402

BLOCK_SIZE = 30


def cases():
    """Per message: (name, rclpy's read, cdr's read, rclpy's write, cdr's write)."""
    samples = np.random.default_rng(0).standard_normal(BLOCK_SIZE)
    sensor = SensorBlock(block=7, first_sample=210, sample_time_s=1 / 30000, scheme="irc",
                         reference=array.array("d", samples), actuator_v=array.array("d", samples),
                         sensor_v=array.array("d", samples))
    sensor_bytes = serialize_message(sensor)
    estimate = ParameterEstimate(block=7, method="algebraic", converged=False,
                                 omega_n_rad_s=3172.0, sigma=2280.0, zeta=0.01,
                                 convergence_ratio=0.3, operation_time_s=0.002, restarts=3,
                                 forgetting_factor=1.0)
    estimate.header.frame_id = "/x"
    estimate_bytes = serialize_message(estimate)
    mode = SupervisorMode(block=7, closed_loop_observer=0.01, open_loop_observer=0.0)
    mode.header.frame_id = "/x"
    mode_bytes = serialize_message(mode)
    return [
        ("SensorBlock", lambda: deserialize_message(sensor_bytes, SensorBlock),
         lambda: cdr.read_sensor_block(sensor_bytes), lambda: serialize_message(sensor),
         lambda: cdr.write_sensor_block("", 0.007, 7, 210, 1 / 30000, 0, "irc", samples,
                                        samples, samples)),
        ("ParameterEstimate", lambda: deserialize_message(estimate_bytes, ParameterEstimate),
         lambda: cdr.read_estimate(estimate_bytes), lambda: serialize_message(estimate),
         lambda: cdr.write_estimate("/x", 0.007, 7, 0, "algebraic", False, 3172.0, 2280.0,
                                    0.01, 0.3, 0.002, 3, 1.0, "")),
        ("SupervisorMode", lambda: deserialize_message(mode_bytes, SupervisorMode),
         lambda: cdr.read_mode(mode_bytes), lambda: serialize_message(mode),
         lambda: cdr.write_mode("/x", 0, 7000000, 7, 0, 0.01, 0.0, 0.0, "")),
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--number", type=int, default=20000, help="calls a repeat")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    print(f"machine: {machine()}; {load()}")

    def best_us(call) -> float:
        return min(timeit.repeat(call, number=args.number, repeat=args.repeats)) \
            / args.number * 1e6

    print(f"{'message':18s} {'read: rclpy':>12s} {'cdr':>6s} {'ratio':>6s}   "
          f"{'write: rclpy':>12s} {'cdr':>6s} {'ratio':>6s}   (us a message, best of "
          f"{args.repeats})")
    for name, rclpy_read, cdr_read, rclpy_write, cdr_write in cases():
        times = [best_us(call) for call in (rclpy_read, cdr_read, rclpy_write, cdr_write)]
        print(f"{name:18s} {times[0]:12.2f} {times[1]:6.2f} {times[0] / times[1]:6.1f}   "
              f"{times[2]:12.2f} {times[3]:6.2f} {times[2] / times[3]:6.1f}")
    print(f"  {load()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
