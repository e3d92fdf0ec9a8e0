"""Realtime pacing under CPU load: deadline misses are counted, published in diagnostics at
WARN level and reported at the end, never silent."""
import sys

import pytest

pytestmark = [pytest.mark.graph, pytest.mark.timeout(120)]

BURN = "import time\nend = time.monotonic() + 20\nwhile time.monotonic() < end:\n    pass\n"

LISTEN = """
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
rclpy.init()
node = rclpy.create_node("listener")
seen = []
node.create_subscription(DiagnosticArray, "/x/diagnostics", seen.append, 100)
import time
end = time.monotonic() + 85    # the rig's start-up may include compiling its loop (cold cache)
while time.monotonic() < end and not any(
        kv.key == "finished" and kv.value == "true" for m in seen for kv in m.status[0].values):
    rclpy.spin_once(node, timeout_sec=0.1)
for m in seen:
    s = m.status[0]
    values = {kv.key: kv.value for kv in s.values}
    print("diag", int.from_bytes(s.level, "little"), values["deadline_misses"], values["finished"])
"""


def test_deadline_misses_are_counted_and_published(processes, python):
    burner = processes.start([sys.executable, "-c", BURN])
    listener = processes.start([python, "-c", LISTEN])
    # blocks of 3 samples at 30 kHz: a deadline every 100 us, more than one rclpy publish
    # costs here, so the rig must fall behind
    rig = processes.node("nanopos_rig", "rig", "-r", "__ns:=/x", "-p", "pacing:=realtime",
                         "-p", "block_size:=3", "-p", "duration_s:=2.0")
    out, _ = rig.communicate(timeout=90)
    assert rig.returncode == 0, out
    listened, _ = listener.communicate(timeout=60)
    burner.kill()
    diags = [line.split() for line in listened.splitlines() if line.startswith("diag")]
    assert diags, listened
    level, misses, finished = diags[-1][1:]
    assert finished == "true" and int(misses) > 0 and int(level) == 1    # WARN
    assert "rig finished: 20000 blocks" in out
