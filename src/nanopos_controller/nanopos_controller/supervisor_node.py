"""The ``supervisor`` node: POEDM mode switching (``poedm.Poedm``) for one axis.

It answers every sensor block with one ``SupervisorMode`` (a lockstep peer of the rig): the
mode the rig is to run from the next block on, the two observers and, in identification, the
standard deviation of the identification noise. With ``wait_for_estimate`` it answers block k
only once estimate k has arrived as well, so that its decision depends on the same data in
every run. ``~/identify`` (std_srvs/Trigger) asks for an identification at the next block,
as the ``identify_at_s`` parameter does at given simulated times (``Poedm.request_identification``).
It reads the blocks and the estimates from their CDR bytes and writes its modes as CDR bytes
(``nanopos_common.cdr``).
"""
from __future__ import annotations

from rclpy.node import Node
from std_srvs.srv import Trigger

from nanopos_common import cdr
from nanopos_common.acks import wait_for_acks
from nanopos_common.entry import run_node
from nanopos_common.estimation_methods import identification_by_forgetting_factor
from nanopos_common.matching import serve_endpoints_matched
from nanopos_common.params import declare_schema
from nanopos_common.qos import BLOCKS, EVENTS, LATCHED
from nanopos_interfaces.msg import ParameterEstimate, SensorBlock, SupervisorMode

from .poedm import Poedm, warm_up
from .supervisor_settings import SUPERVISOR_PARAMETERS, supervisor_settings

__all__ = ["Supervisor", "main"]


class Supervisor(Node):
    def __init__(self, **node_options):
        """``node_options``: rclpy ``Node`` keyword arguments (a container's node-local ROS
        arguments, ``nanopos_bringup.container``)."""
        super().__init__("supervisor", **node_options)
        values = declare_schema(self, SUPERVISOR_PARAMETERS, supervisor_settings,
                                read_only=[p.name for p in SUPERVISOR_PARAMETERS])
        settings, self.wait_for_estimate = supervisor_settings(values)
        self.poedm = Poedm(settings)
        warm_up()     # before the rig can see this peer: no compile in a lockstep wait
        self.mode_pub = self.create_publisher(SupervisorMode, "mode", LATCHED)
        self.namespace = self.get_namespace()     # the modes' frame id
        self.create_subscription(SensorBlock, "sensor", self._on_block, BLOCKS, raw=True)
        self.create_subscription(ParameterEstimate, "estimate", self._on_estimate, EVENTS,
                                 raw=True)
        self.blocks: dict[int, cdr.SensorBlockFields] = {}
        self.estimates: dict[int, cdr.EstimateFields] = {}
        self.next_block = None
        self.create_service(Trigger, "~/identify", self._on_identify)
        serve_endpoints_matched(self)

    def _on_identify(self, _request, response):
        response.success = self.poedm.request_identification()
        response.message = ("identification at the next block" if response.success else
                            "refused: an identification is running")
        self.get_logger().info(f"~/identify: {response.message}")
        return response

    def _on_block(self, data: bytes):
        block = cdr.read_sensor_block(data)
        self.blocks[block.block] = block
        self._answer_ready()

    def _on_estimate(self, data: bytes):
        estimate = cdr.read_estimate(data)
        self.estimates[estimate.block] = estimate
        self._answer_ready()

    def _answer_ready(self):
        """Answer blocks in order, each once its data (and estimate, if waited for) is in."""
        if self.next_block is None and self.blocks:
            self.next_block = min(self.blocks)
        while self.next_block in self.blocks and (
                not self.wait_for_estimate or self.next_block in self.estimates):
            block = self.blocks.pop(self.next_block)
            estimate = self.estimates.pop(self.next_block, None)
            self.poedm.observe_block(block.reference, block.sensor_v)
            if estimate is not None:
                self.poedm.observe_estimate(estimate.converged, estimate.omega_n_rad_s,
                                            estimate.forgetting_factor,
                                            has_forgetting=identification_by_forgetting_factor(
                                                estimate.method))
            end_s = (block.first_sample + len(block.sensor_v)) * block.sample_time_s
            decision = self.poedm.decide(end_s)
            stamped = estimate if estimate is not None else block
            self.mode_pub.publish(cdr.write_mode(
                self.namespace, stamped.stamp_sec, stamped.stamp_nanosec, block.block,
                decision.mode, decision.closed_loop_observer, decision.open_loop_observer,
                decision.identification_std_v, decision.reason))
            if decision.reason:
                self.get_logger().info(f"block {block.block}: {decision.reason}")
            self.next_block += 1

    def close(self):
        """Wait until the reliable readers have every mode published."""
        wait_for_acks(self, (self.mode_pub,))


def main(args=None):
    raise SystemExit(run_node(Supervisor, args))


if __name__ == "__main__":
    main()
