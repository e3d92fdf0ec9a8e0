"""Sensor blocks and estimates read many at a time (``cdr_batches``) equal the per-message CDR
decoders' records, in file order, when messages of one length differ in their strings (a law
that changes), in their layout (a frame id one byte longer and a law one byte shorter: the same
length, other offsets), and in their length (another block size, a reason)."""
import math

import numpy as np
import pytest

serialization = pytest.importorskip(
    "rclpy.serialization", reason="rclpy is not importable: source scripts/env.sh")
msgs = pytest.importorskip(
    "nanopos_interfaces.msg",
    reason="nanopos_interfaces is not importable: source scripts/env.sh (colcon-built workspace)")

from nanopos_bringup import recording  # noqa: E402  (after the skips above)
from nanopos_bringup.cdr_batches import read_batch, sensor_layout  # noqa: E402
from nanopos_common.stamps import stamp  # noqa: E402


def _block(k, frame_id="/x", scheme="irc", size=30):
    block = msgs.SensorBlock(block=k, first_sample=30 * k, sample_time_s=1 / 30e3, mode=k % 2,
                             scheme=scheme, reference=np.linspace(0, 1, size) + k,
                             actuator_v=np.full(size, -0.5 * k), sensor_v=np.arange(size) * k)
    block.header.stamp, block.header.frame_id = stamp(k * 1e-3 + 1e-10), frame_id
    return serialization.serialize_message(block)


def _estimate(k, reason="", method="algebraic"):
    estimate = msgs.ParameterEstimate(block=k, mode=1, method=method, converged=k % 3 == 0,
                                      omega_n_rad_s=4500.0 + k if k % 4 else math.nan,
                                      sigma=2600.0 - k, zeta=0.01 * k, convergence_ratio=0.1,
                                      operation_time_s=1.8e-3, restarts=k, forgetting_factor=1.0,
                                      reason=reason)
    estimate.header.stamp, estimate.header.frame_id = stamp(k * 1e-3), "/x"
    return serialization.serialize_message(estimate)


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b))


SENSORS = ([_block(k) for k in range(4)] + [_block(4, scheme="ppf")]
           + [_block(5, frame_id="/xy", scheme="ir")] + [_block(6, size=7)] + [_block(7)])
ESTIMATES = ([_estimate(k) for k in range(5)] + [_estimate(5, reason="misfit 0.004 > 0.003")]
             + [_estimate(6, method="delta_rls")] + [_estimate(7)])


def test_the_crafted_messages_test_what_they_say():
    assert len(SENSORS[4]) == len(SENSORS[5]) == len(SENSORS[0]) != len(SENSORS[6])
    batch = read_batch(SENSORS[:6], sensor_layout)
    assert batch.rows.tolist() == [0, 1, 2, 3, 4]      # the other layout is left out
    assert batch.values["scheme"] == ["irc"] * 4 + ["ppf"]


def test_sensor_blocks_in_batches_equal_the_per_message_decoder():
    axis = recording.AxisRecording("/x")
    recording._blocks_of(axis, list(enumerate(SENSORS)))
    singles = [recording._sensor(data, i) for i, data in enumerate(SENSORS)]
    assert axis.block_time_s.tolist() == [b[0] for b in singles]
    assert axis.block_index.tolist() == [b[1] for b in singles]
    assert axis.block_first_sample.tolist() == [b[2] for b in singles]
    assert axis.block_mode.tolist() == [b[4] for b in singles]
    assert axis.block_scheme == [b[5] for b in singles]
    assert axis.block_samples.tolist() == [b[6] for b in singles]
    assert axis.sample_time_s == singles[-1][3]
    for i, name in enumerate(("reference", "actuator_v", "sensor_v")):
        expected = np.frombuffer(b"".join(bytes(b[7 + i]) for b in singles), "<f8")
        assert np.array_equal(getattr(axis, name), expected), name


def test_estimates_in_batches_equal_the_per_message_decoder():
    got = recording._estimates_of(list(enumerate(ESTIMATES)))
    expected = [recording._estimate(data, i) for i, data in enumerate(ESTIMATES)]
    assert len(got) == len(expected)
    for record, want in zip(got, expected):
        assert all(_same(a, b) and type(a) is type(b) for a, b in zip(record, want)), record


def test_a_batch_that_does_not_decode_is_named_by_its_message(tmp_path):
    builder = recording._AxisBuilder("/x")
    builder.defer("sensor", 0, SENSORS[0])
    builder.defer("sensor", 1, SENSORS[1][:40])
    with pytest.raises(ValueError, match=r"message 1 \(/x/sensor\) does not decode"):
        recording._finished(builder, "/x", tmp_path / "bag.mcap")


def test_a_batch_that_fails_is_read_one_by_one():
    """A block whose arrays differ in length cannot be laid out as a batch; the reader falls
    back to the per-message decoder for the axis, as before batches."""
    odd = msgs.SensorBlock(block=9, first_sample=270, sample_time_s=1 / 30e3, scheme="irc",
                           reference=[1.0] * 30, actuator_v=[2.0] * 30, sensor_v=[3.0] * 29)
    odd.header.frame_id = "/x"
    builder = recording._AxisBuilder("/x")
    for index, data in enumerate(SENSORS[:3] + [serialization.serialize_message(odd)]):
        builder.defer("sensor", index, data)
    axis = recording._finished(builder, "/x", "bag.mcap")
    assert axis.block_index.tolist() == [0, 1, 2, 9]
    assert axis.block_samples.tolist() == [30, 30, 30, 29]
    assert axis.sensor_v[-29:].tolist() == [3.0] * 29
