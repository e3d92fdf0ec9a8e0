"""QoS profiles of the nanopos graph (DESIGN.md, Graph): one place, shared by every node."""
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

__all__ = ["BLOCKS", "LATCHED", "EVENTS", "DEFAULT", "TOPIC_QOS", "qos_for_topic"]

# Sensor blocks: reliable and deep, so that no block is lost while a subscriber is busy.
BLOCKS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
# Truth, tunings and modes: the last value is what a late joiner needs.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Per-block answers (estimates): reliable and deep; transient local so that a reader that
# matches late (a recorder) still gets the answers to the first blocks.
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEFAULT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

# The profile of each topic of the graph, by its name relative to the axis namespace.
TOPIC_QOS = {"sensor": BLOCKS, "truth": LATCHED, "estimate": EVENTS, "tuning": LATCHED,
             "mode": LATCHED, "diagnostics": DEFAULT, "clock": DEFAULT}


def qos_for_topic(topic: str) -> QoSProfile:
    """The graph's profile for a fully qualified topic name (by its last component)."""
    return TOPIC_QOS.get(topic.rstrip("/").rsplit("/", 1)[-1], DEFAULT)
