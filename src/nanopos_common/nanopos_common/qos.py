"""QoS profiles of the nanopos graph (DESIGN.md, Graph): one place, shared by every node."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["BLOCKS", "LATCHED", "EVENTS", "DEFAULT", "TOPIC_QOS", "qos_for_topic"]

# Sensor blocks: reliable, and deep enough (10 s of 1 ms blocks) that a subscriber running
# behind under load loses nothing: a reliable keep-last reader evicts unread samples once its
# depth is full. Keep-all was tried and rejected: the publisher then blocks on DDS
# acknowledgements (about 3 ms a block here) even when the reader keeps up.
BLOCKS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
# Truth, tunings and modes: the last value is what a late joiner needs.
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Per-block answers (estimates): reliable and as deep as blocks; transient local so that a
# reader that matches late (a recorder) still gets the answers to the first blocks.
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)
DEFAULT = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                     reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

# The profile of each topic of the graph, by its name relative to the axis namespace.
# /clock and scalars go out once per block: keep-all like the blocks.
TOPIC_QOS = {"sensor": BLOCKS, "scalars": BLOCKS, "truth": LATCHED, "estimate": EVENTS,
             "tuning": LATCHED, "mode": LATCHED, "diagnostics": DEFAULT, "clock": BLOCKS,
             "scan": BLOCKS}


def qos_for_topic(topic: str) -> QoSProfile:
    """The graph's profile for a fully qualified topic name (by its last component)."""
    return TOPIC_QOS.get(topic.rstrip("/").rsplit("/", 1)[-1], DEFAULT)
