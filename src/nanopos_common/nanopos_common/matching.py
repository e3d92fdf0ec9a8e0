"""Matched endpoints before a run starts: named readers, not a count of subscribers.

A recording is complete only if every reader that must hear the run (the recorder, a live
``nanopos record``, a bridge, each lockstep peer) has matched every publisher of the run before
block 0 goes out. A subscriber count cannot tell a ``topic echo`` from the recorder, and the
graph (``get_*_info_by_topic``) only says which endpoints exist: whether two endpoints have
matched is seen from each end alone, as the matched count of its own publisher or
subscription. So every node answers for its own subscriptions on the ``~/endpoints_matched``
service (``nanopos_interfaces/srv/EndpointsMatched``) and the rig checks its own publishers
(docs/reliability.md, "Complete recordings").

An end has matched the other side of its topic when its matched count reaches the number of
QoS-compatible endpoints the graph shows on the other side, and every endpoint that must be
there (by node name) is among them.
"""
from __future__ import annotations

from typing import Callable, Iterable, Sequence

from rclpy.node import Node
from rclpy.qos import QoSCompatibility, qos_check_compatible

from nanopos_interfaces.srv import EndpointsMatched

__all__ = ["SERVICE", "node_fqn", "subscriptions_unmatched", "publishers_unmatched",
           "serve_endpoints_matched"]

SERVICE = "endpoints_matched"   # ~/endpoints_matched on every node that reads the graph


def node_fqn(namespace: str, name: str) -> str:
    """``/x`` and ``rig`` -> ``/x/rig``; ``/`` and ``recorder`` -> ``/recorder``."""
    return f"{namespace.rstrip('/')}/{name}"


def _compatible(publisher_qos, reader_qos) -> bool:
    compatibility, _ = qos_check_compatible(publisher_qos, reader_qos)
    return compatibility != QoSCompatibility.ERROR


def _names(infos) -> set[str]:
    """The nodes of graph endpoints (an endpoint listed before its node has no name yet)."""
    return {node_fqn(info.node_namespace, info.node_name) for info in infos
            if info.node_namespace.startswith("/")}


def _unmatched(ends, pairs, other_side, other_role, matched_count, compatible):
    """What is not matched of ``(topic, other node)`` pairs on the topics of ``ends`` (this
    node's publishers or subscriptions by topic), one line each, and the topics it has."""
    missing, topics = [], []
    for topic, other in pairs:
        end = ends.get(topic)
        if end is None:
            continue
        if topic not in topics:
            topics.append(topic)
        infos = other_side(topic)
        if other not in _names(infos):
            missing.append(f"{topic}: {other_role} {other} not seen")
            continue
        wanted = sum(compatible(end.qos_profile, info.qos_profile) for info in infos)
        matched = matched_count(end)
        if matched < wanted:
            missing.append(f"{topic}: {matched} of {wanted} {other_role}s matched")
    return missing, topics


def subscriptions_unmatched(node: Node, pairs: Iterable[tuple[str, str]]) -> tuple[list, list]:
    """Of the ``(topic, publisher node)`` pairs on topics ``node`` subscribes to: what is not
    matched yet (one line each) and the topics it reads."""
    return _unmatched({s.topic_name: s for s in node.subscriptions}, pairs,
                      node.get_publishers_info_by_topic, "publisher",
                      lambda end: end.get_publisher_count(),
                      lambda mine, theirs: _compatible(theirs, mine))


def publishers_unmatched(node: Node, pairs: Iterable[tuple[str, str]]) -> list[str]:
    """Of the ``(topic, reader node)`` pairs on topics ``node`` publishes: what is not matched
    yet, one line each."""
    missing, _ = _unmatched({p.topic_name: p for p in node.publishers}, pairs,
                            node.get_subscriptions_info_by_topic, "reader",
                            lambda end: end.get_subscription_count(), _compatible)
    return missing


def serve_endpoints_matched(node: Node,
                            before: Callable[[Sequence[str]], None] | None = None) -> None:
    """Offer ``~/endpoints_matched`` on ``node``. ``before(topics)`` runs first with the
    requested topics (a discovering recorder subscribes to the ones it does not read yet)."""

    def answer(request, response):
        if before is not None:
            before(list(request.topics))
        missing, reads = subscriptions_unmatched(node, zip(request.topics, request.publishers))
        response.ready = not missing
        response.missing = "; ".join(missing)
        response.reads = reads
        return response

    node.create_service(EndpointsMatched, f"~/{SERVICE}", answer)
