"""The graph split across two hosts: network namespaces joined by a veth pair, rig and
recorder on one, estimator and controller on the other. Discovery is explicit (static peers,
localhost otherwise), Fast DDS is held to UDPv4 so that shared memory cannot short-cut the
network, and every address lives inside the namespaces this test creates."""
import os
import shutil
import subprocess

import pytest

from nanopos_bringup.bag import BagReader
from nanopos_bringup.environment import executable_path
from nanopos_bringup.launch import node_command
from nanopos_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(180)]

RIG_IP, PEER_IP = "169.254.77.1", "169.254.77.2"   # link-local, only inside the namespaces


def _ip(*args, check=True):
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check)


@pytest.fixture
def two_hosts():
    if shutil.which("ip") is None or os.geteuid() != 0:
        pytest.skip("needs iproute2 and root to create network namespaces")
    tag = str(os.getpid() % 100000)
    rig_ns, peer_ns = f"nprig{tag}", f"nppeer{tag}"
    if _ip("netns", "add", rig_ns, check=False).returncode != 0:
        pytest.skip("this machine does not allow network namespaces")
    try:
        _ip("netns", "add", peer_ns)
        _ip("link", "add", f"vr{tag}", "type", "veth", "peer", "name", f"vp{tag}")
        _ip("link", "set", f"vr{tag}", "netns", rig_ns)
        _ip("link", "set", f"vp{tag}", "netns", peer_ns)
        for ns, dev, ip in ((rig_ns, f"vr{tag}", RIG_IP), (peer_ns, f"vp{tag}", PEER_IP)):
            _ip("-n", ns, "addr", "add", f"{ip}/24", "dev", dev)
            _ip("-n", ns, "link", "set", dev, "up")
            _ip("-n", ns, "link", "set", "lo", "up")
        yield rig_ns, peer_ns
    finally:
        for ns in (rig_ns, peer_ns):
            _ip("netns", "del", ns, check=False)


def test_graph_across_two_namespaces(two_hosts, processes, tmp_path):
    rig_ns, peer_ns = two_hosts
    scenario = load_scenario("payload_up").with_duration(0.15)
    nodes = {n.name: n for n in scenario.nodes}
    params = tmp_path / "params"
    params.mkdir()
    bag = tmp_path / "bag"
    base = dict(processes.env, FASTDDS_BUILTIN_TRANSPORTS="UDPv4",
                ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rig_env = dict(base, ROS_STATIC_PEERS=PEER_IP)
    peer_env = dict(base, ROS_STATIC_PEERS=RIG_IP)
    topics = scenario.record_topics()

    def in_ns(ns, command):
        return ["ip", "netns", "exec", ns, *command]

    recorder = processes.start(in_ns(rig_ns, [
        str(executable_path("nanopos_bringup", "recorder")), "--ros-args",
        "-p", f"output_dir:={bag}", "-p", f"topics:={list(topics)}",
        "-p", f"types:={list(topics.values())}"]), env=rig_env)
    estimator = processes.start(in_ns(peer_ns, node_command(nodes["estimator"], params)),
                                env=peer_env)
    controller = processes.start(in_ns(peer_ns, node_command(nodes["controller"], params)),
                                 env=peer_env)
    rig = processes.start(in_ns(rig_ns, node_command(nodes["rig"], params)), env=rig_env)
    out, _ = rig.communicate(timeout=150)
    assert rig.returncode == 0, out
    assert "started without all subscribers" not in out, out
    assert "silent" not in out, out
    for proc in (estimator, controller, recorder):
        proc.send_signal(2)
        proc.wait(30)
    estimates, tunings, first = [], [], []
    for topic, _, _, msg in BagReader(bag).messages(["/x/estimate", "/x/tuning", "/x/sensor"]):
        if topic == "/x/sensor":
            first.append(msg.first_sample)
        elif topic == "/x/estimate":
            estimates.append(msg.block)
        elif msg.accepted:
            tunings.append(msg.block)
    assert first == [30 * k for k in range(150)]
    assert estimates == list(range(150))          # every block answered from the other host
    assert tunings                                # and retuned from there
