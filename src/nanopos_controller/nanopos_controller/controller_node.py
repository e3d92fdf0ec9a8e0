"""The ``controller`` node: retunes the rig's control law from the estimator's estimates.

On every converged ``estimate`` it answers with one ``ControllerTuning`` on ``tuning``
(``retune.Retuner``): accepted (the rig applies it at its next block boundary) or refused with
the reason (estimate out of bounds or not finite, rule failed, predicted loop unstable or short
of margin, rate limit, ``auto_retune`` off). In lockstep the rig waits for that answer.
``~/retune`` (std_srvs/Trigger) recomputes a tuning from the last converged estimate. Its
counts go out on ``diagnostics`` at most once a wall second, and once more when it closes.
"""
from __future__ import annotations

import math
import time

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.node import Node
from rclpy.serialization import deserialize_message
from std_srvs.srv import Trigger

from nanopos_common.acks import wait_for_acks
from nanopos_common.cdr import estimate_block_converged
from nanopos_common.diagnostics import diagnostic_array
from nanopos_common.entry import run_node
from nanopos_common.matching import serve_endpoints_matched
from nanopos_common.params import declare_schema, parameter_values
from nanopos_common.qos import DEFAULT, EVENTS, LATCHED
from nanopos_common.stamps import seconds
from nanopos_interfaces.msg import ControllerTuning, ParameterEstimate

from . import stability
from .controller_settings import CONTROLLER_PARAMETERS, controller_settings
from .retune import Decision, decide

__all__ = ["Controller", "main"]

DIAGNOSTICS_PERIOD_S = 1.0    # wall time between diagnostics (and one more on close)


class Controller(Node):
    def __init__(self, **node_options):
        """``node_options``: rclpy ``Node`` keyword arguments (a container's node-local ROS
        arguments, ``nanopos_bringup.container``)."""
        super().__init__("controller", **node_options)
        values = declare_schema(self, CONTROLLER_PARAMETERS, controller_settings)
        self.retuner = controller_settings(values).configure()
        stability.warm_up()     # before the rig can see this peer: no compile in a lockstep wait
        self.add_post_set_parameters_callback(self._on_parameters_set)
        self.tuning_pub = self.create_publisher(ControllerTuning, "tuning", LATCHED)
        self.diagnostics_pub = self.create_publisher(DiagnosticArray, "diagnostics", DEFAULT)
        self.create_subscription(ParameterEstimate, "estimate", self._on_estimate, EVENTS,
                                 raw=True)
        self.create_service(Trigger, "~/retune", self._on_retune)
        serve_endpoints_matched(self)
        self.last_estimate: ParameterEstimate | None = None
        self.counts = {"accepted": 0, "refused": 0}
        self.last_stamp, self.last_reason = Time(), ""
        self.last_diagnostics_s = -math.inf

    def _on_parameters_set(self, _parameters):
        controller_settings(parameter_values(self, CONTROLLER_PARAMETERS)).configure(self.retuner)

    def _on_estimate(self, data: bytes):
        """An estimate's CDR bytes (``nanopos_common.cdr``): most are not converged and are
        not answered, so only a converged one is turned into a message."""
        if not estimate_block_converged(data)[1]:
            return
        msg = self.last_estimate = deserialize_message(data, ParameterEstimate)
        decision = self.retuner.answer(msg.omega_n_rad_s, msg.zeta, msg.sigma,
                                       seconds(msg.header.stamp), mode=msg.mode)
        self._publish(msg, decision)

    def _publish(self, estimate: ParameterEstimate, decision: Decision):
        tuning = ControllerTuning(block=estimate.block, scheme=self.retuner.scheme,
                                  accepted=decision.accepted, reason=decision.reason,
                                  names=list(decision.names), values=list(decision.values),
                                  estimate=estimate)
        tuning.header.stamp = estimate.header.stamp
        tuning.header.frame_id = self.get_namespace()
        self.tuning_pub.publish(tuning)
        self.counts["accepted" if decision.accepted else "refused"] += 1
        # the tunings are on the topic (and in the recording): no log line per tuning
        # (rclpy finds the caller's file and line with inspect), in the rig's lockstep wait
        if decision.accepted or decision.reason.startswith("rate limit"):
            self.get_logger().debug(f"block {estimate.block}: {decision.reason}")
        else:
            self.get_logger().warning(f"block {estimate.block}: refused: {decision.reason}")
        self.last_stamp, self.last_reason = estimate.header.stamp, decision.reason
        now_s = time.monotonic()
        if now_s - self.last_diagnostics_s >= DIAGNOSTICS_PERIOD_S:
            self.last_diagnostics_s = now_s
            self._publish_diagnostics()

    def _publish_diagnostics(self):
        self.diagnostics_pub.publish(diagnostic_array(
            self.last_stamp, f"{self.get_namespace().rstrip('/')}/controller",
            {**self.counts, "tunings_published": sum(self.counts.values()),
             "last_reason": self.last_reason}))

    def close(self):
        """Report the final counts, then wait until the reliable readers have everything."""
        self._publish_diagnostics()
        wait_for_acks(self, (self.tuning_pub, self.diagnostics_pub))

    def _on_retune(self, request, response):
        if self.last_estimate is None:
            response.success, response.message = False, "no converged estimate yet"
            return response
        estimate = self.last_estimate
        decision = decide(self.retuner.scheme, estimate.omega_n_rad_s, estimate.zeta,
                          estimate.sigma, rig=self.retuner.rig, bounds=self.retuner.bounds)
        self._publish(estimate, decision)
        response.success, response.message = decision.accepted, decision.reason
        return response


def main(args=None):
    raise SystemExit(run_node(Controller, args))


if __name__ == "__main__":
    main()
