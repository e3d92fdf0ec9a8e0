"""The one recording reader (``nanopos_bringup.recording``): its typed records equal what
``mcap_ros2`` decodes (walked by ``mcap``'s own reader, not ours), on a synthetic recording
whose messages are serialised by rclpy with every alignment of the header's frame id, empty
arrays and strings, NaN and two axes, and on recordings of the launched graph (``poedm``, whose
supervisor publishes modes, and ``two_axes``); the ``mcap_ros2`` path (``fast=False``, and a
schema whose layout the CDR decoders do not read) gives the same records; a recording cut
anywhere reads up to its last complete message; the decoders' layouts are the installed
message definitions."""
import math
import os
import pathlib

import numpy as np
import pytest

serialization = pytest.importorskip(
    "rclpy.serialization", reason="rclpy is not importable: source scripts/env.sh")
msgs = pytest.importorskip(
    "nanopos_interfaces.msg",
    reason="nanopos_interfaces is not importable: source scripts/env.sh (colcon-built workspace)")

from builtin_interfaces.msg import Time  # noqa: E402  (after the skip above)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from mcap.reader import make_reader  # noqa: E402
from mcap.records import Schema  # noqa: E402
from mcap.writer import CompressionType, Writer  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Header, String  # noqa: E402

from nanopos_bringup import recording as recording_module  # noqa: E402
from nanopos_bringup.bag import BagReader, BagWriter, RecordedChannel  # noqa: E402
from nanopos_bringup.message_definitions import full_definition  # noqa: E402
from nanopos_bringup.recording import read_recording, sensor_block_number  # noqa: E402
from nanopos_bringup.scenario import GRAPH_TOPICS, load_scenario  # noqa: E402
from nanopos_common.stamps import seconds  # noqa: E402

FRAMES = ["", "/x", "abc", "/x/rig", "frame_5", "/long/frame", "ü", "1234567"]  # lengths 0-7
TYPES = {"/clock": "rosgraph_msgs/msg/Clock", "/diagnostics": GRAPH_TOPICS["diagnostics"],
         "/z/sensor": "std_msgs/msg/String",     # a graph leaf of another type: counted only
         **{f"/{axis}/{leaf}": type_name for axis in ("x", "y")
            for leaf, type_name in GRAPH_TOPICS.items()}}


def _header(k: int) -> Header:
    return Header(stamp=Time(sec=k // 7, nanosec=(k * 123_456_789) % 1_000_000_000),
                  frame_id=FRAMES[k % len(FRAMES)])


def _estimate(k: int, axis: str):
    return msgs.ParameterEstimate(
        header=_header(k), block=k, mode=k % 2, method=["algebraic", "vff_rls", ""][k % 3],
        converged=k % 3 == 0, omega_n_rad_s=math.nan if k % 5 == 4 else 4500.0 + k,
        sigma=3200.0 - k, zeta=0.01 * (k + 1), convergence_ratio=1.0 / (k + 1),
        operation_time_s=k * 1e-4, restarts=k // 2, forgetting_factor=0.99 if axis == "y" else 1.0,
        reason="" if k % 2 else f"re-initiated {axis} {k}")


def _messages(k: int, axis: str):
    """The messages of block ``k`` of ``axis``: every graph type, edge cases in turn."""
    n = 30 if axis == "x" else 7
    first = k * n + (5 if axis == "x" and k >= 4 else 0)        # a gap on /x from block 4
    rng = np.random.default_rng(k)
    yield f"/{axis}/sensor", msgs.SensorBlock(
        header=_header(k), block=k, first_sample=first, sample_time_s=1 / 30000, mode=k % 2,
        scheme=["irc", "", "open_loop"][k % 3], reference=rng.normal(size=n).tolist(),
        actuator_v=rng.normal(size=n).tolist(),
        sensor_v=[math.nan if k == 2 and i == 0 else v for i, v in
                  enumerate(rng.normal(size=n).tolist())])
    yield f"/{axis}/scalars", msgs.BlockScalars(header=_header(k), block=k)
    if k % 3 == 0:
        omega = [4500.0 + k, 8100.0][:1 + k % 2] if k != 6 else []
        yield f"/{axis}/truth", msgs.ModalParameters(
            header=_header(k), first_sample=first, omega_n_rad_s=omega,
            zeta=[0.01] * len(omega), sigma=[3200.0] * len(omega), static_gain=0.5 + k,
            reason="" if k == 3 else f"payload event {k}")
    yield f"/{axis}/estimate", _estimate(k, axis)
    if k % 2:
        names = [] if k % 4 == 1 else ["k_d", "d", "k_t"]
        yield f"/{axis}/tuning", msgs.ControllerTuning(
            header=_header(k + 1), block=k, scheme="irc", accepted=k % 4 == 3,
            reason="rate limit" if k % 4 == 1 else "", names=names,
            values=[1.0 + k, -0.7, 400.0][:len(names)], estimate=_estimate(k + 2, axis))
    yield f"/{axis}/mode", msgs.SupervisorMode(
        header=_header(k), block=k, mode=(k // 3) % 2, closed_loop_observer=0.1 * k,
        open_loop_observer=math.inf if k == 5 else 0.01, identification_std_v=0.02,
        reason="" if k % 2 else "excitation too low")
    if k % 2 == 0:
        statuses = [DiagnosticStatus(level=bytes([k % 4]), name=f"/{axis}/rig",
                                     message=["running", ""][k % 2 + (k == 4)],
                                     hardware_id=FRAMES[k % len(FRAMES)],
                                     values=[KeyValue(key="blocks_published", value=str(k)),
                                             KeyValue(key="real_time_factor", value="1.5"),
                                             KeyValue(key="", value="")][:k % 4 + 1])]
        if k % 4 == 0:
            statuses.append(DiagnosticStatus(name=f"/{axis}/estimator", values=[]))
        yield f"/{axis}/diagnostics", DiagnosticArray(header=_header(k), status=statuses)


def _write(folder: pathlib.Path) -> pathlib.Path:
    writer = BagWriter(folder)
    for topic, type_name in TYPES.items():
        writer.add_topic(topic, type_name)
    for k in range(12):
        writer.write("/clock", serialization.serialize_message(Clock(clock=_header(k).stamp)), 0)
        for axis in ("x", "y") if k % 4 else ("y", "x"):
            for topic, message in _messages(k, axis):
                writer.write(topic, serialization.serialize_message(message), k)
        if k == 7:
            writer.write("/diagnostics", serialization.serialize_message(
                DiagnosticArray(status=[DiagnosticStatus(name="recorder")])), k)
            writer.write("/z/sensor", serialization.serialize_message(String(data="x")), k)
    writer.close()
    return writer.path


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    return _write(tmp_path_factory.mktemp("recording") / "bag")


def _decoded(mcap: pathlib.Path):
    """``(index, topic, type, log_time_ns, decoded)`` of every message in file order, by
    ``mcap``'s reader and ``mcap_ros2``'s decoder."""
    with open(mcap, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for index, (schema, channel, message, decoded) in enumerate(
                reader.iter_decoded_messages(log_time_order=False)):
            yield index, channel.topic, schema.name, message.log_time, decoded


def _same(a, b) -> bool:
    """Equal, NaN equal to NaN, of the same kind (tuple against tuple, int against int)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(map(_same, a, b))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    return type(a) is type(b) and a == b


def _plain(value):
    return tuple(_plain(v) for v in value) if isinstance(value, list) else value


def _check_record(record, message, index: int) -> None:
    """Every field of a record against the decoded message it came from."""
    assert record.index == index
    assert record.time_s == seconds(message.header.stamp)
    for name in record._fields[2:]:
        if name == "estimate":
            _check_record(record.estimate, message.estimate, index)
            continue
        assert _same(getattr(record, name), _plain(getattr(message, name))), name


def assert_records_are_mcap_ros2s(mcap: pathlib.Path, *, fast: bool = True) -> None:
    """``read_recording`` against every message decoded by mcap_ros2, field by field."""
    got = read_recording(mcap, fast=fast)
    counts, last_ns, expected = {}, 0, {}
    for index, topic, type_name, log_ns, m in _decoded(mcap):
        counts[topic] = counts.get(topic, 0) + 1
        last_ns = max(last_ns, log_ns)
        namespace, _, leaf = topic.rpartition("/")
        if GRAPH_TOPICS.get(leaf) != type_name or leaf == "scalars":
            continue
        axis = expected.setdefault(namespace or "/", {"blocks": [], "records": {}})
        if leaf == "sensor":
            axis["blocks"].append(m)
        elif leaf == "diagnostics":
            for status in m.status:
                axis["records"].setdefault(leaf, []).append((index, m, status))
        else:
            axis["records"].setdefault(leaf, []).append((index, m))
    assert got.counts == counts and list(got.counts) == list(counts)
    assert got.messages == sum(counts.values()) and got.last_log_time_ns == last_ns
    assert got.complete and not got.problem
    assert list(got.axes) == list(expected)
    for namespace, want in expected.items():
        axis, blocks = got.axes[namespace], want["blocks"]
        assert axis.blocks == len(blocks)
        for name, field in (("block_index", "block"), ("block_first_sample", "first_sample"),
                            ("block_mode", "mode")):
            assert getattr(axis, name).tolist() == [getattr(b, field) for b in blocks], name
        assert axis.block_scheme == [b.scheme for b in blocks]
        assert axis.block_time_s.tolist() == [seconds(b.header.stamp) for b in blocks]
        assert axis.block_samples.tolist() == [len(b.sensor_v) for b in blocks]
        for name in ("reference", "actuator_v", "sensor_v"):
            flat = [v for b in blocks for v in getattr(b, name)]
            np.testing.assert_array_equal(getattr(axis, name), np.array(flat, float))
        if blocks:
            assert axis.sample_time_s == blocks[-1].sample_time_s
        records = want["records"]
        for leaf, attribute in (("truth", "truth"), ("estimate", "estimates"),
                                ("tuning", "tunings"), ("mode", "modes")):
            assert len(getattr(axis, attribute)) == len(records.get(leaf, []))
            for record, (index, message) in zip(getattr(axis, attribute), records.get(leaf, [])):
                _check_record(record, message, index)
        statuses = records.get("diagnostics", [])
        assert len(axis.diagnostics) == len(statuses)
        for record, (index, array, status) in zip(axis.diagnostics, statuses):
            assert (record.index, record.time_s) == (index, seconds(array.header.stamp))
            assert (record.name, record.level, record.message, record.hardware_id) == (
                status.name, status.level, status.message, status.hardware_id)
            assert record.values == {kv.key: kv.value for kv in status.values}


@pytest.mark.parametrize("fast", [True, False], ids=["cdr", "mcap_ros2"])
def test_records_are_what_mcap_ros2_decodes(synthetic, fast):
    assert_records_are_mcap_ros2s(synthetic, fast=fast)


def test_axes_blocks_gaps_and_statuses(synthetic):
    got = read_recording(synthetic.parent)
    assert list(got.axes) == ["/y", "/x", "/"]            # "/": the root /diagnostics
    x, y = got.axes["/x"], got.axes["/y"]
    assert (x.blocks, x.gaps, x.end_sample) == (12, 1, 11 * 30 + 5 + 30)
    assert (y.gaps, y.sample_index.tolist()) == (0, list(range(12 * 7)))
    assert x.sample_index[4 * 30] == 4 * 30 + 5
    assert x.last_status("rig", "real_time_factor")["blocks_published"] == "10"
    assert x.last_status("estimator") == {} and x.last_status("controller") is None
    assert got.counts["/z/sensor"] == 1 and "/z" not in got.axes


@pytest.mark.graph
@pytest.mark.timeout(240)
@pytest.mark.parametrize("name, duration_s", [("poedm", 0.3), ("two_axes", 0.05)])
def test_records_of_launched_runs_are_what_mcap_ros2_decodes(tmp_path, name, duration_s):
    from nanopos_bringup.launch import launch

    summary = launch(load_scenario(name), duration_s=duration_s, run_dir=tmp_path / name,
                     domain_id=60 + os.getpid() % 20, out=None)
    assert summary.ok, summary.format()
    mcap = next(pathlib.Path(summary.bag_dir).glob("*.mcap"))
    assert_records_are_mcap_ros2s(mcap)
    got = read_recording(mcap)
    assert all(axis.blocks and axis.estimates and axis.diagnostics for axis in
               (got.axes[ns] for ns in load_scenario(name).rigs))
    assert name != "poedm" or got.axes["/x"].modes


def test_a_cut_recording_reads_up_to_its_last_complete_message(synthetic, tmp_path):
    """Cut at every 97th byte: the records are those of the first messages of the whole file
    (a prefix of it, each message whole), and the reading says where it ended."""
    data = synthetic.read_bytes()
    whole = list(BagReader(synthetic).messages(decode=False))
    cut = tmp_path / "cut.mcap"
    recovered, full = [], read_recording(synthetic).axes["/x"]
    for size in range(0, len(data), 97):
        cut.write_bytes(data[:size])
        reader = BagReader(cut)
        got = list(reader.messages(decode=False))
        assert got == whole[:len(got)]
        assert not reader.complete and "recording ends early" in reader.problem
        recording = read_recording(cut)
        assert recording.messages == len(got) == sum(recording.counts.values())
        assert not recording.complete and recording.problem == reader.problem
        if "/x" in recording.axes:
            x = recording.axes["/x"]
            np.testing.assert_array_equal(x.sensor_v, full.sensor_v[:x.sensor_v.size])
            assert _same(x.estimates, full.estimates[:len(x.estimates)])
            assert _same(x.diagnostics, full.diagnostics[:len(x.diagnostics)])
        recovered.append(len(got))
    assert recovered == sorted(recovered) and recovered[-1] > 0.9 * len(whole)


def test_a_schema_the_decoders_do_not_read_is_decoded_by_mcap_ros2(tmp_path):
    """A SensorBlock whose definition has one more field at its end: its channel is read
    through mcap_ros2 and gives the same blocks."""
    definition = full_definition(GRAPH_TOPICS["sensor"]).replace(
        "float64[] sensor_v", "float64[] sensor_v\nuint32 extra", 1)
    path = tmp_path / "other.mcap"
    blocks = [m for k in range(3) for t, m in _messages(k, "x") if t == "/x/sensor"]
    with open(path, "wb") as stream:
        writer = Writer(stream, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema(name=GRAPH_TOPICS["sensor"], encoding="ros2msg",
                                        data=definition.encode())
        channel = writer.register_channel(topic="/x/sensor", message_encoding="cdr",
                                          schema_id=schema)
        for k, block in enumerate(blocks):
            data = serialization.serialize_message(block)
            data += bytes(-len(data) % 4) + (7 + k).to_bytes(4, "little")   # the extra field
            writer.add_message(channel, log_time=k, data=data, publish_time=k)
        writer.finish()
    decodable = RecordedChannel(1, "/x/sensor", GRAPH_TOPICS["sensor"], "cdr",
                                Schema(id=1, name=GRAPH_TOPICS["sensor"], encoding="ros2msg",
                                       data=definition.encode()),
                                {})
    assert not recording_module._fast_decodable("sensor", decodable)
    axis = read_recording(path).axes["/x"]
    assert axis.block_index.tolist() == [0, 1, 2]
    np.testing.assert_array_equal(axis.reference, np.concatenate([b.reference for b in blocks]))


@pytest.mark.parametrize("leaf", recording_module.DECODED_TOPICS)
def test_the_decoders_read_the_installed_definitions(leaf):
    """A changed ``.msg`` of a graph type fails here: its CDR decoder must change with it."""
    type_name = GRAPH_TOPICS[leaf]
    schema = Schema(id=1, name=type_name, encoding="ros2msg",
                    data=full_definition(type_name).encode())
    assert recording_module._fast_decodable(
        leaf, RecordedChannel(1, f"/x/{leaf}", type_name, "cdr", schema, {}))


def test_sensor_block_number_reads_the_block_field():
    for k in (0, 1, 2**40 + 3):
        block = msgs.SensorBlock(header=_header(k % 8), block=k, reference=[1.0])
        assert sensor_block_number(serialization.serialize_message(block)) == k


def test_a_missing_recording_is_a_one_line_error(tmp_path):
    with pytest.raises(ValueError, match="no such file or folder"):
        read_recording(tmp_path / "nope")
    with pytest.raises(ValueError, match="no .mcap file in the folder"):
        read_recording(tmp_path)
