"""The ``estimator`` node: one ParameterEstimate per sensor block.

``converged`` is true only for a block in which an estimate was accepted (the last one if
several were), and only if that estimate is finite and positive; otherwise the message carries
the running values and the convergence ratio. The estimator re-initiates on ``~/reset``
(std_srvs/Trigger), on a change of the block's ``mode`` (for instance entering open-loop
identification), on a gap in ``first_sample`` (also counted in diagnostics), on a block whose
arrays differ in length, and by itself on non-finite samples; the reason goes out in
``reason``. It is a lockstep peer of the rig: every block gets its answer.
"""
from __future__ import annotations

import math

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_srvs.srv import Trigger

from nanopos_common.diagnostics import diagnostic_array
from nanopos_common.entry import run_node
from nanopos_common.params import declare_schema, parameter_values
from nanopos_common.qos import BLOCKS, DEFAULT, EVENTS
from nanopos_interfaces.msg import ParameterEstimate, SensorBlock

from .estimator_settings import ESTIMATOR_PARAMETERS, estimator_settings, make_estimator

__all__ = ["Estimator", "main"]


def _stamp(time_s: float) -> Time:
    nanoseconds = int(round(time_s * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


class Estimator(Node):
    def __init__(self):
        super().__init__("estimator")
        values = declare_schema(self, ESTIMATOR_PARAMETERS, estimator_settings)
        # compile (or load) the per-sample code before the rig can see this peer
        method, settings = estimator_settings(values)
        make_estimator(method, settings, 1.0 / values["sample_rate_hz"]).update(
            np.zeros(16), np.zeros(16))
        self.add_post_set_parameters_callback(lambda _: self._rebuild("parameters changed"))
        self.estimate_pub = self.create_publisher(ParameterEstimate, "estimate", EVENTS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "diagnostics", DEFAULT)
        self.create_subscription(SensorBlock, "sensor", self._on_block, BLOCKS)
        self.create_service(Trigger, "~/reset", self._on_reset)
        self.estimator = None
        self.sample_time_s = math.nan
        self.expected_sample: int | None = None
        self.mode: int | None = None
        self.pending_reason = ""
        self.counts = {"blocks": 0, "converged": 0, "gaps": 0, "bad_blocks": 0,
                       "refused_nonfinite": 0}
        self.restarts_before = 0

    def _rebuild(self, reason: str):
        if self.estimator is not None:
            self.restarts_before += self.estimator.restarts + 1
        self.estimator = None
        self.pending_reason = reason

    def _on_reset(self, request, response):
        self._rebuild("reset requested")
        response.success, response.message = True, "estimator re-initiated"
        return response

    def _ensure_estimator(self, sample_time_s: float):
        if self.estimator is None or sample_time_s != self.sample_time_s:
            method, settings = estimator_settings(parameter_values(self, ESTIMATOR_PARAMETERS))
            self.method = method
            self.estimator = make_estimator(method, settings, sample_time_s)
            self.sample_time_s = sample_time_s

    def _on_block(self, msg: SensorBlock):
        self.counts["blocks"] += 1
        u = np.asarray(msg.actuator_v, dtype=float)
        y = np.asarray(msg.sensor_v, dtype=float)
        reason = ""
        if self.expected_sample is not None and msg.first_sample != self.expected_sample:
            self.counts["gaps"] += 1
            reason = (f"gap in first_sample: expected {self.expected_sample}, "
                      f"got {msg.first_sample}")
        elif self.mode is not None and msg.mode != self.mode:
            reason = f"mode changed from {self.mode} to {msg.mode}"
        if reason:
            self._rebuild(reason)
        self.expected_sample = msg.first_sample + len(y)
        self.mode = msg.mode
        self._ensure_estimator(msg.sample_time_s)
        answer = ParameterEstimate(block=msg.block, method=self.method, forgetting_factor=1.0)
        answer.header.stamp = _stamp(self.expected_sample * msg.sample_time_s)
        answer.header.frame_id = self.get_namespace()
        if len(u) != len(y) or len(y) == 0:
            self.counts["bad_blocks"] += 1
            self._rebuild(f"block {msg.block} has {len(u)} actuator and {len(y)} sensor samples")
            self._ensure_estimator(msg.sample_time_s)
            estimates = []
        else:
            before = self.estimator.restart_counts
            estimates = self.estimator.update(u, y)
            after = self.estimator.restart_counts
            if any(after[k] > before[k] for k in after if k != "accepted") \
                    and not self.pending_reason:
                self.pending_reason = self.estimator.last_reset_reason
        accepted = estimates[-1] if estimates else None
        if accepted is not None and not all(
                math.isfinite(v) and v > 0 for v in (accepted.omega_n_rad_s, accepted.sigma,
                                                     accepted.zeta)):
            self.counts["refused_nonfinite"] += 1
            self.pending_reason = f"estimate not finite and positive: {accepted}"
            accepted = None
        if accepted is not None:
            answer.converged = True
            answer.omega_n_rad_s = accepted.omega_n_rad_s
            answer.sigma = accepted.sigma
            answer.zeta = accepted.zeta
            answer.convergence_ratio = accepted.convergence_ratio
            answer.operation_time_s = accepted.operation_time_s
            self.counts["converged"] += 1
        else:
            running = self.estimator.running
            answer.omega_n_rad_s = running.omega_n_rad_s
            answer.sigma = running.sigma
            answer.zeta = running.zeta
            answer.convergence_ratio = running.convergence_ratio
            answer.operation_time_s = running.window_time_s
        answer.restarts = self.restarts_before + self.estimator.restarts
        answer.reason = self.pending_reason
        self.pending_reason = ""
        self.estimate_pub.publish(answer)
        if self.counts["blocks"] % 100 == 0 or reason:
            self.diagnostics_pub.publish(diagnostic_array(
                answer.header.stamp, f"{self.get_namespace().rstrip('/')}/estimator",
                {**self.counts, "restarts": answer.restarts, "last_reason": reason}))


def main(args=None):
    raise SystemExit(run_node(Estimator, args))


if __name__ == "__main__":
    main()
