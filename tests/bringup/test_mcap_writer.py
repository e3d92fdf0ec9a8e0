"""The recorder's MCAP writer: byte for byte the file mcap's own writer gives, readable by
mcap's readers with their CRCs checked, and by the project's reader."""
from __future__ import annotations

import io
import random

import pytest
from mcap.reader import NonSeekingReader, SeekingReader
from mcap.writer import CompressionType, Writer

from nanopos_bringup.bag import BagReader
from nanopos_bringup.mcap_writer import McapWriter


def _calls(seed: int, n_messages: int, late_channel_at: int | None):
    """A run of writer calls: two schemas and channels (the second registered part-way), and
    messages of 0 to 2000 bytes whose log times go back and forth."""
    rng = random.Random(seed)
    calls = [("schema", "a/msg/A", b"int32 x"), ("channel", "/a", 1, {"offered_qos_profiles": ""})]
    channels = [1]
    for k in range(n_messages):
        if k == late_channel_at:
            calls += [("schema", "b/msg/B", b"float64 y"), ("channel", "/b", 2, {})]
            channels.append(2)
        log_ns = max(0, 1_000_000 * k + rng.randrange(-3_000_000, 3_000_000))
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 2000)))
        calls.append(("message", rng.choice(channels), log_ns, data, k))
    return calls


def _write_ours(calls, chunk_bytes: int) -> bytes:
    stream = io.BytesIO()
    writer = McapWriter(stream, chunk_bytes=chunk_bytes)
    writer.start(profile="ros2", library="nanopos")
    for call in calls:
        if call[0] == "schema":
            writer.register_schema(call[1], "ros2msg", call[2])
        elif call[0] == "channel":
            writer.register_channel(call[1], "cdr", call[2], call[3])
        else:
            _, channel, log_ns, data, sequence = call
            writer.add_message(channel, log_ns, data, log_ns, sequence)
    writer.finish()
    return stream.getvalue()


def _write_mcaps(calls, chunk_bytes: int) -> bytes:
    stream = io.BytesIO()
    writer = Writer(stream, chunk_size=chunk_bytes, compression=CompressionType.NONE)
    writer.start(profile="ros2", library="nanopos")
    for call in calls:
        if call[0] == "schema":
            writer.register_schema(name=call[1], encoding="ros2msg", data=call[2])
        elif call[0] == "channel":
            writer.register_channel(topic=call[1], message_encoding="cdr", schema_id=call[2],
                                    metadata=call[3])
        else:
            _, channel, log_ns, data, sequence = call
            writer.add_message(channel, log_time=log_ns, data=data, publish_time=log_ns,
                               sequence=sequence)
    writer.finish()
    return stream.getvalue()


CASES = [  # seed, messages, where the second channel starts, chunk bytes
    (1, 3000, 700, 64 * 1024),
    (2, 400, None, 1024),
    (3, 50, 49, 64 * 1024),        # the second channel's schema lands in the last chunk
    (4, 1, None, 64 * 1024),
    (5, 0, None, 64 * 1024),       # schemas and channels, no message
    (6, 500, 0, 1),                # a chunk per message
]


@pytest.mark.parametrize("seed, n_messages, late_channel_at, chunk_bytes", CASES)
def test_the_file_is_mcaps_own_byte_for_byte(seed, n_messages, late_channel_at, chunk_bytes):
    calls = _calls(seed, n_messages, late_channel_at)
    assert _write_ours(calls, chunk_bytes) == _write_mcaps(calls, chunk_bytes)


@pytest.mark.parametrize("reader", [SeekingReader, NonSeekingReader])
def test_mcaps_readers_get_every_message_with_the_crcs_checked(reader):
    calls = _calls(7, 2000, 300)
    data = _write_ours(calls, 16 * 1024)
    sent = [(c[1], c[2], c[3], c[4]) for c in calls if c[0] == "message"]
    got = [(channel.id, message.log_time, message.data, message.sequence)
           for _, channel, message in reader(io.BytesIO(data), validate_crcs=True)
           .iter_messages(log_time_order=False)]
    assert got == sent
    summary = SeekingReader(io.BytesIO(data), validate_crcs=True).get_summary()
    assert summary.statistics.message_count == len(sent)
    assert summary.statistics.channel_message_counts == {
        channel: sum(1 for s in sent if s[0] == channel) for channel in (1, 2)}
    assert summary.statistics.message_start_time == min(s[1] for s in sent)
    assert summary.statistics.message_end_time == max(s[1] for s in sent)


def test_a_file_cut_inside_a_chunk_reads_up_to_its_last_whole_chunk(tmp_path):
    calls = _calls(8, 1500, None)
    data = _write_ours(calls, 8 * 1024)
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[:len(data) // 2])
    sent = [c[3] for c in calls if c[0] == "message"]
    reader = BagReader(path)
    got = [bytes(data) for _, _, data in reader.raw()]
    assert 0 < len(got) < len(sent)
    assert got == sent[:len(got)]
    assert not reader.complete and "ends early" in reader.problem
