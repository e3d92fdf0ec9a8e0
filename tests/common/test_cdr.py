"""The per-block messages' CDR readers and writers against rclpy's own serialisation: what
``cdr`` reads from rclpy's bytes is the message, and rclpy reads ``cdr``'s bytes as the message.

Frame ids, strings and array lengths are drawn so that every alignment moves (a string's
length decides where the next 8-byte field starts, an empty array has no padding)."""
import array
import random

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from nanopos_common import cdr
from nanopos_common.stamps import stamp
from nanopos_interfaces.msg import ParameterEstimate, SensorBlock, SupervisorMode

SEEDS = range(40)


def _text(rng: random.Random) -> str:
    return "".join(rng.choice("abc/_xyzé") for _ in range(rng.randrange(0, 12)))


def _samples(rng: random.Random, count: int) -> np.ndarray:
    return np.array([rng.uniform(-10.0, 10.0) for _ in range(count)])


def _sensor_values(seed: int) -> dict:
    rng = random.Random(seed)
    count = rng.choice([0, 1, 2, 3, 30, 31])
    return dict(frame_id=_text(rng), time_s=rng.uniform(0.0, 300.0),
                block=rng.randrange(2 ** 40), first_sample=rng.randrange(2 ** 40),
                sample_time_s=rng.uniform(1e-6, 1e-3), mode=rng.randrange(256),
                scheme=_text(rng), reference=_samples(rng, count),
                actuator_v=_samples(rng, rng.choice([count, 0, 5])),
                sensor_v=_samples(rng, count))


def _estimate_values(seed: int) -> dict:
    rng = random.Random(1000 + seed)
    return dict(frame_id=_text(rng), time_s=rng.uniform(0.0, 300.0),
                block=rng.randrange(2 ** 40), mode=rng.randrange(256), method=_text(rng),
                converged=rng.random() < 0.5, omega_n_rad_s=rng.uniform(0, 1e4),
                sigma=rng.uniform(0, 1e4), zeta=rng.uniform(0, 1),
                convergence_ratio=rng.uniform(0, 1), operation_time_s=rng.uniform(0, 1),
                restarts=rng.randrange(2 ** 32), forgetting_factor=rng.uniform(0.9, 1.0),
                reason=_text(rng))


def _sensor_message(values: dict) -> SensorBlock:
    msg = SensorBlock(block=values["block"], first_sample=values["first_sample"],
                      sample_time_s=values["sample_time_s"], mode=values["mode"],
                      scheme=values["scheme"])
    msg.header.frame_id, msg.header.stamp = values["frame_id"], stamp(values["time_s"])
    for name in ("reference", "actuator_v", "sensor_v"):
        setattr(msg, name, array.array("d", values[name]))
    return msg


def _estimate_message(values: dict) -> ParameterEstimate:
    fields = {k: v for k, v in values.items() if k not in ("frame_id", "time_s")}
    msg = ParameterEstimate(**fields)
    msg.header.frame_id, msg.header.stamp = values["frame_id"], stamp(values["time_s"])
    return msg


def _assert_same(decoded, msg) -> None:
    assert (decoded.stamp_sec, decoded.stamp_nanosec) == (msg.header.stamp.sec,
                                                          msg.header.stamp.nanosec)
    for name in decoded._fields[2:]:    # the frame id is skipped
        expected = getattr(msg, name)
        if isinstance(expected, array.array):
            np.testing.assert_array_equal(getattr(decoded, name), np.asarray(expected))
        else:
            assert getattr(decoded, name) == expected, name


@pytest.mark.parametrize("seed", SEEDS)
def test_sensor_block_read_from_rclpy_bytes(seed):
    msg = _sensor_message(_sensor_values(seed))
    decoded = cdr.read_sensor_block(serialize_message(msg))
    _assert_same(decoded, msg)
    for name in ("reference", "actuator_v", "sensor_v"):
        array_read = getattr(decoded, name)
        assert array_read.flags.writeable and array_read.flags.aligned


@pytest.mark.parametrize("seed", SEEDS)
def test_sensor_block_written_reads_back_in_rclpy(seed):
    values = _sensor_values(seed)
    decoded = deserialize_message(cdr.write_sensor_block(**values), SensorBlock)
    assert decoded == _sensor_message(values)


@pytest.mark.parametrize("seed", SEEDS)
def test_estimate_block_and_flag_read_from_rclpy_bytes(seed):
    msg = _estimate_message(_estimate_values(seed))
    assert cdr.estimate_block_converged(serialize_message(msg)) == (msg.block, msg.converged)


def _mode_values(seed: int) -> dict:
    rng = random.Random(2000 + seed)
    return dict(frame_id=_text(rng), stamp_sec=rng.randrange(2 ** 31),
                stamp_nanosec=rng.randrange(10 ** 9), block=rng.randrange(2 ** 40),
                mode=rng.randrange(256), closed_loop_observer=rng.uniform(-1, 1e3),
                open_loop_observer=rng.uniform(-1, 1e3), identification_std_v=rng.uniform(0, 1),
                reason=_text(rng))


def _mode_message(values: dict) -> SupervisorMode:
    msg = SupervisorMode(**{k: v for k, v in values.items() if not k.startswith(("frame",
                                                                                 "stamp"))})
    msg.header.frame_id = values["frame_id"]
    msg.header.stamp.sec, msg.header.stamp.nanosec = values["stamp_sec"], values["stamp_nanosec"]
    return msg


# the estimate and the mode: values, message, cdr's reader and writer, the message type
SCALAR_MESSAGES = {
    "estimate": (_estimate_values, _estimate_message, cdr.read_estimate, cdr.write_estimate,
                 ParameterEstimate),
    "mode": (_mode_values, _mode_message, cdr.read_mode, cdr.write_mode, SupervisorMode),
}


@pytest.mark.parametrize("kind", SCALAR_MESSAGES)
@pytest.mark.parametrize("seed", SEEDS)
def test_read_from_rclpy_bytes(kind, seed):
    values_of, message_of, read, _, _ = SCALAR_MESSAGES[kind]
    msg = message_of(values_of(seed))
    _assert_same(read(serialize_message(msg)), msg)


@pytest.mark.parametrize("kind", SCALAR_MESSAGES)
@pytest.mark.parametrize("seed", SEEDS)
def test_written_reads_back_in_rclpy(kind, seed):
    values_of, message_of, _, write, message_type = SCALAR_MESSAGES[kind]
    values = values_of(seed)
    assert deserialize_message(write(**values), message_type) == message_of(values)


@pytest.mark.parametrize("read", [cdr.read_sensor_block, cdr.read_estimate,
                                  cdr.estimate_block_converged, cdr.read_mode])
def test_a_big_endian_message_is_refused_by_name(read):
    data = bytearray(serialize_message(_estimate_message(_estimate_values(0))))
    data[1] = 0     # CDR_BE
    with pytest.raises(ValueError, match="not little-endian plain CDR .encapsulation 0000"):
        read(bytes(data))
