"""A scenario launched end to end: every block published is recorded, and the recording opens
with rosbags (the folder, via metadata.yaml) and decodes with mcap_ros2."""
import pathlib

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from nanopos_bringup.launch import launch
from nanopos_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(180)]


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory):
    import os

    run_dir = tmp_path_factory.mktemp("run") / "default"
    domain = 90 + os.getpid() % 10
    summary = launch(load_scenario("default"), duration_s=0.1, run_dir=run_dir,
                     domain_id=domain, out=None)
    return summary


def test_every_block_is_recorded_in_order(recorded_run):
    summary = recorded_run
    assert summary.ok, summary.format()
    axis = summary.axes["/x"]
    assert axis.blocks == 100 and axis.continuous
    assert summary.messages["/x/sensor"] == 100
    assert summary.messages["/x/truth"] == 1          # the payload event comes at 0.15 s
    assert all(code == 0 for code in summary.exit_codes.values()), summary.exit_codes


def test_mcap_ros2_decodes_every_message(recorded_run):
    path = next(pathlib.Path(recorded_run.bag_dir).glob("*.mcap"))
    first_samples = []
    with open(path, "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes   # chunked and indexed
        encodings = {s.encoding for s in summary.schemas.values()}
        assert encodings == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic == "/x/sensor":
                first_samples.append(decoded.first_sample)
                assert len(decoded.sensor_v) == 30
    assert first_samples == [30 * k for k in range(100)]


def test_rosbags_opens_the_folder(recorded_run):
    bag_dir = pathlib.Path(recorded_run.bag_dir)
    metadata = yaml.safe_load((bag_dir / "metadata.yaml").read_text())
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in metadata["rosbag2_bagfile_information"]["topics_with_message_count"]}
    assert counts["/x/sensor"] == 100
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag_dir) as reader:
        for connection in reader.connections:
            store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))
        y = []
        for connection, _, raw in reader.messages():
            if connection.topic == "/x/sensor":
                y.extend(store.deserialize_cdr(raw, connection.msgtype).sensor_v)
        assert reader.message_count == sum(counts.values())
    y = np.asarray(y)
    assert y.size == 3000 and np.max(y) > 0.15      # the step response rings above 0.1 V


def test_every_message_is_placed_in_simulation_time(recorded_run):
    """Log times come from the messages' stamps (the recorder's own diagnostics from the
    simulation time reached): 0.1 s simulated spans 0.1 s of the recording, not wall time."""
    path = next(pathlib.Path(recorded_run.bag_dir).glob("*.mcap"))
    with open(path, "rb") as stream:
        log_times_s = [message.log_time * 1e-9
                       for _, channel, message in make_reader(stream).iter_messages()]
    assert min(log_times_s) >= 0.0 and max(log_times_s) <= 0.1 + 1e-9
    metadata = yaml.safe_load((pathlib.Path(recorded_run.bag_dir) / "metadata.yaml").read_text())
    info = metadata["rosbag2_bagfile_information"]
    assert info["duration"]["nanoseconds"] <= 100_000_000
    assert info["starting_time"]["nanoseconds_since_epoch"] < 1_000_000
