"""Ending a node without losing what its reliable readers have not acknowledged yet.

``wait_for_acks`` waits, publisher by publisher, until every matched reliable reader has
acknowledged every message: for as long as the acknowledgements make progress, and no longer
than ``stall_s`` without progress. rclpy shows progress only per publisher (one becomes fully
acknowledged, or its readers leave: a reader that has gone no longer holds the others up), so
that is what counts. When it gives up, the log names the topics and the readers still on them.

How fast a live reader acknowledges depends on the writer's heartbeat period: Fast DDS's
default of 3 s made each node's shutdown wait up to 3 s per publisher; the project's DDS
profile (``config/dds/fastdds.xml``) sets 50 ms (docs/reliability.md).
"""
from __future__ import annotations

import time
from typing import Iterable

from rclpy.duration import Duration

from .matching import node_fqn

__all__ = ["ACK_STALL_S", "wait_for_acks"]

ACK_STALL_S = 5.0    # wall seconds without progress after which a node stops waiting
_SLICE_S = 0.05      # one wait_for_all_acked call


def wait_for_acks(node, publishers: Iterable, stall_s: float = ACK_STALL_S) -> bool:
    """Wait until ``publishers`` (of ``node``) are acknowledged by all their readers; False
    (and a warning naming what is left) if ``stall_s`` passed with no progress."""
    pending = {p: p.get_subscription_count() for p in publishers}
    last_progress = time.monotonic()
    slice_ = Duration(nanoseconds=int(_SLICE_S * 1e9))
    while pending:
        for publisher in list(pending):
            readers = publisher.get_subscription_count()
            if readers == 0 or publisher.wait_for_all_acked(slice_):
                del pending[publisher]
                last_progress = time.monotonic()
            elif readers < pending[publisher]:
                pending[publisher] = readers
                last_progress = time.monotonic()
        if pending and time.monotonic() - last_progress > stall_s:
            left = []
            for publisher in pending:
                names = sorted(node_fqn(i.node_namespace, i.node_name) for i in
                               node.get_subscriptions_info_by_topic(publisher.topic_name))
                left.append(f"{publisher.topic_name} (readers: {', '.join(names) or 'none seen'})")
            node.get_logger().warning(
                f"gave up waiting for acknowledgements after {stall_s:g} s without progress: "
                + "; ".join(left))
            return False
    return True
