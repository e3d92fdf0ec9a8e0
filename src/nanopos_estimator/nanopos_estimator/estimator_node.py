"""The ``estimator`` node: one ParameterEstimate per sensor block (``block_answers``).

``converged`` is true only for a block in which an estimate was accepted, and only if it is
finite and positive; otherwise the message carries the running values and the convergence
ratio. Re-initiation on ``~/reset`` (std_srvs/Trigger), on a mode change, on a gap in
``first_sample`` (counted in diagnostics), on a malformed block and on non-finite samples; the
reason goes out in ``reason``. It is a lockstep peer of the rig: every block gets its answer.
Blocks are read from, and estimates written as, their CDR bytes (``nanopos_common.cdr``).
"""
from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from std_srvs.srv import Trigger

from nanopos_common import cdr
from nanopos_common.acks import wait_for_acks
from nanopos_common.diagnostics import diagnostic_array
from nanopos_common.entry import run_node
from nanopos_common.matching import serve_endpoints_matched
from nanopos_common.params import declare_schema, parameter_values
from nanopos_common.qos import BLOCKS, DEFAULT, EVENTS
from nanopos_common.stamps import stamp
from nanopos_interfaces.msg import ParameterEstimate, SensorBlock

from .block_answers import BlockEstimator
from .estimator_settings import ESTIMATOR_PARAMETERS, estimator_settings
from .methods import make_estimator

__all__ = ["Estimator", "main"]


class Estimator(Node):
    def __init__(self, **node_options):
        """``node_options``: rclpy ``Node`` keyword arguments (a container's node-local ROS
        arguments, ``nanopos_bringup.container``)."""
        super().__init__("estimator", **node_options)
        values = declare_schema(self, ESTIMATOR_PARAMETERS, estimator_settings)
        method, settings = estimator_settings(values)
        # compile (or load) the per-sample code before the rig can see this peer
        make_estimator(method, settings, 1.0 / values["sample_rate_hz"]).update(
            np.zeros(16), np.zeros(16))
        self.blocks = BlockEstimator(method, settings)
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.estimate_pub = self.create_publisher(ParameterEstimate, "estimate", EVENTS)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "diagnostics", DEFAULT)
        self.create_subscription(SensorBlock, "sensor", self._on_block, BLOCKS, raw=True)
        self.create_service(Trigger, "~/reset", self._on_reset)
        serve_endpoints_matched(self)
        self.last_answer = None
        self.namespace = self.get_namespace()     # the estimates' frame id

    def _on_parameters_set(self, _parameters):
        method, settings = estimator_settings(parameter_values(self, ESTIMATOR_PARAMETERS))
        self.blocks.method, self.blocks.settings = method, settings
        self.blocks.reset("parameters changed")

    def _on_reset(self, request, response):
        self.blocks.reset("reset requested")
        response.success, response.message = True, "estimator re-initiated"
        return response

    def _on_block(self, data: bytes):
        block = cdr.read_sensor_block(data)
        answer = self.blocks.answer(block.block, block.first_sample, block.sample_time_s,
                                    block.mode, block.actuator_v, block.sensor_v)
        self.estimate_pub.publish(cdr.write_estimate(
            self.namespace, answer.end_time_s, answer.block, answer.mode, self.blocks.method,
            answer.converged, answer.omega_n_rad_s, answer.sigma, answer.zeta,
            answer.convergence_ratio, answer.operation_time_s, answer.restarts,
            answer.forgetting_factor, answer.reason))
        self.last_answer = answer
        if self.blocks.counts["blocks"] % 100 == 0 or answer.gap:
            self._publish_diagnostics()

    def _publish_diagnostics(self):
        answer = self.last_answer
        self.diagnostics_pub.publish(diagnostic_array(
            stamp(answer.end_time_s) if answer else Time(),
            f"{self.namespace.rstrip('/')}/estimator",
            {**self.blocks.counts, "estimates_published": self.blocks.counts["blocks"],
             "restarts": answer.restarts if answer else 0,
             "last_reason": answer.reason if answer else ""}))

    def close(self):
        """Report the final counts, then wait until the reliable readers have everything."""
        self._publish_diagnostics()
        wait_for_acks(self, (self.estimate_pub, self.diagnostics_pub))


def main(args=None):
    raise SystemExit(run_node(Estimator, args))


if __name__ == "__main__":
    main()
