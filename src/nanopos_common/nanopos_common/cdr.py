"""The graph's per-block messages, ``SensorBlock``, ``ParameterEstimate`` and
``SupervisorMode``, read from and written as their CDR bytes.

Every block the rig publishes a sensor block, the estimator answers it with an estimate, which
the rig, the controller and the supervisor read, and a supervisor answers it with a mode.
rclpy converts each message it takes into Python objects and each one it publishes back into
C (7-17 us a message here, ``scripts/bench_cdr.py``); a node that subscribes with ``raw=True``
and publishes ``bytes`` reads or writes the same message in 0.6-6 us. What a reader on the
graph receives is the same message: ros2cli, a bag reader or Foxglove decode these bytes as
they decode rclpy's.

The bytes are little-endian plain CDR as rmw_fastrtps writes it: a 4-byte encapsulation header
(``00 01 00 00``), then every primitive aligned to its size from the start of the payload, a
string as a ``uint32`` length (with its NUL) and its bytes, a ``float64[]`` as a ``uint32``
count, aligned to 8 when it has items, and its items. Padding is written as zeros (rclpy leaves
whatever its buffer held, so the bytes need not be equal, only the message). A writer packs
the whole message with one ``struct`` layout, kept per length of its strings and arrays.

The field orders are those of ``nanopos_interfaces/msg/SensorBlock.msg``,
``ParameterEstimate.msg`` and ``SupervisorMode.msg``; ``tests/common/test_cdr.py`` checks every
reader and writer against rclpy's own serialisation, for frame ids, strings and array lengths
that move every alignment.
"""
from __future__ import annotations

import functools
import struct
from typing import NamedTuple

import numpy as np

from .stamps import stamp_parts

__all__ = ["SensorBlockFields", "EstimateFields", "ModeFields", "read_sensor_block",
           "write_sensor_block", "read_estimate", "write_estimate", "read_mode", "write_mode"]

_ENCAPSULATION = b"\x00\x01\x00\x00"
_PAYLOAD = len(_ENCAPSULATION)     # alignment counts from here
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")
_DOUBLE = struct.Struct("<d")
_SENSOR_SCALARS = struct.Struct("<QQdB")    # block, first_sample, sample_time_s, mode
_ESTIMATE_FIRST = struct.Struct("<QB")      # block, mode (of an estimate and of a mode)
_ESTIMATE_DOUBLES = struct.Struct("<5d")    # omega_n, sigma, zeta, ratio, operation time
_MODE_DOUBLES = struct.Struct("<3d")        # the two observers, identification noise
_F64 = np.dtype("<f8")


class SensorBlockFields(NamedTuple):
    """A sensor block as read: the sample arrays are aligned, writable copies."""

    stamp_sec: int
    stamp_nanosec: int
    frame_id: str
    block: int
    first_sample: int
    sample_time_s: float
    mode: int
    scheme: str
    reference: np.ndarray
    actuator_v: np.ndarray
    sensor_v: np.ndarray


class EstimateFields(NamedTuple):
    """A parameter estimate as read (the fields of ``ParameterEstimate.msg``, in its order)."""

    stamp_sec: int
    stamp_nanosec: int
    frame_id: str
    block: int
    mode: int
    method: str
    converged: bool
    omega_n_rad_s: float
    sigma: float
    zeta: float
    convergence_ratio: float
    operation_time_s: float
    restarts: int
    forgetting_factor: float
    reason: str


class ModeFields(NamedTuple):
    """A supervisor's mode as read (the fields of ``SupervisorMode.msg``, in its order)."""

    stamp_sec: int
    stamp_nanosec: int
    frame_id: str
    block: int
    mode: int
    closed_loop_observer: float
    open_loop_observer: float
    identification_std_v: float
    reason: str


def _aligned(offset: int, size: int) -> int:
    """``offset`` (into the bytes) moved up to a multiple of ``size`` from the payload."""
    return offset + (-(offset - _PAYLOAD) % size)


def _read_string(data, offset: int) -> tuple[str, int]:
    offset = _aligned(offset, 4)
    (length,) = _U32.unpack_from(data, offset)
    start = offset + 4
    return bytes(data[start:start + length - 1]).decode("utf-8"), start + length


def _read_doubles(data, offset: int) -> tuple[np.ndarray, int]:
    offset = _aligned(offset, 4)
    (count,) = _U32.unpack_from(data, offset)
    offset += 4
    if count:
        offset = _aligned(offset, 8)
    values = np.frombuffer(data, _F64, count, offset).copy()
    return values, offset + 8 * count


def _stamp(data) -> tuple[int, int]:
    """The header's stamp, once the encapsulation says little-endian plain CDR (what every
    Jazzy RMW writes for ROS types on a little-endian host)."""
    if data[0] != 0 or data[1] != 1:
        raise ValueError(f"message is not little-endian plain CDR (encapsulation "
                         f"{bytes(data[:4]).hex()}): nanopos_common.cdr reads only that")
    return _STAMP.unpack_from(data, _PAYLOAD)


def read_sensor_block(data) -> SensorBlockFields:
    """The fields of a serialised ``SensorBlock`` (what a ``raw=True`` subscription gives)."""
    sec, nanosec = _stamp(data)
    frame_id, offset = _read_string(data, _PAYLOAD + 8)
    offset = _aligned(offset, 8)
    block, first_sample, sample_time_s, mode = _SENSOR_SCALARS.unpack_from(data, offset)
    scheme, offset = _read_string(data, offset + _SENSOR_SCALARS.size)
    reference, offset = _read_doubles(data, offset)
    actuator_v, offset = _read_doubles(data, offset)
    sensor_v, _ = _read_doubles(data, offset)
    return SensorBlockFields(sec, nanosec, frame_id, block, first_sample, sample_time_s, mode,
                             scheme, reference, actuator_v, sensor_v)


def read_estimate(data) -> EstimateFields:
    """The fields of a serialised ``ParameterEstimate``."""
    sec, nanosec = _stamp(data)
    frame_id, offset = _read_string(data, _PAYLOAD + 8)
    offset = _aligned(offset, 8)
    block, mode = _ESTIMATE_FIRST.unpack_from(data, offset)
    method, offset = _read_string(data, offset + _ESTIMATE_FIRST.size)
    converged = data[offset] != 0
    offset = _aligned(offset + 1, 8)
    doubles = _ESTIMATE_DOUBLES.unpack_from(data, offset)
    offset = _aligned(offset + _ESTIMATE_DOUBLES.size, 4)
    (restarts,) = _U32.unpack_from(data, offset)
    offset = _aligned(offset + 4, 8)
    (forgetting_factor,) = _DOUBLE.unpack_from(data, offset)
    reason, _ = _read_string(data, offset + 8)
    return EstimateFields(sec, nanosec, frame_id, block, mode, method, converged, *doubles,
                          restarts, forgetting_factor, reason)


def read_mode(data) -> ModeFields:
    """The fields of a serialised ``SupervisorMode``."""
    sec, nanosec = _stamp(data)
    frame_id, offset = _read_string(data, _PAYLOAD + 8)
    offset = _aligned(offset, 8)
    block, mode = _ESTIMATE_FIRST.unpack_from(data, offset)
    offset = _aligned(offset + _ESTIMATE_FIRST.size, 8)
    doubles = _MODE_DOUBLES.unpack_from(data, offset)
    reason, _ = _read_string(data, offset + _MODE_DOUBLES.size)
    return ModeFields(sec, nanosec, frame_id, block, mode, *doubles, reason)


class _Format:
    """A ``struct`` format built field by field from the start of the payload, with the
    padding CDR puts before each field."""

    def __init__(self, offset: int = 0):
        self.parts, self.offset = [], offset

    def add(self, code: str, size: int, alignment: int) -> None:
        pad = -self.offset % alignment
        self.parts.append(f"{pad}x{code}" if pad else code)
        self.offset += pad + size

    def string(self, length: int) -> None:
        """A string of ``length`` bytes: its length, then the text (``s`` pads it with NUL)."""
        self.add("I", 4, 4)
        self.add(f"{length + 1}s", length + 1, 1)

    def doubles_count(self, count: int) -> None:
        """A ``float64[]``'s count, and the padding before its first item."""
        self.add("I", 4, 4)
        if count:
            self.add("", 0, 8)

    def struct(self) -> struct.Struct:
        return struct.Struct("<" + "".join(self.parts))


@functools.lru_cache(maxsize=64)
def _estimate_struct(frame_id_bytes: int, method_bytes: int, reason_bytes: int) -> struct.Struct:
    """The whole ``ParameterEstimate`` as one ``struct`` layout, padding included, for strings
    of these lengths (a node's frame id and method stay, its reasons are mostly empty)."""
    layout = _Format()
    layout.add("iI", 8, 4)
    layout.string(frame_id_bytes)
    layout.add("QB", 9, 8)
    layout.string(method_bytes)
    layout.add("?", 1, 1)
    layout.add("5d", 40, 8)
    layout.add("I", 4, 4)
    layout.add("d", 8, 8)
    layout.string(reason_bytes)
    return layout.struct()


@functools.lru_cache(maxsize=64)
def _sensor_struct(frame_id_bytes: int, scheme_bytes: int,
                   counts: tuple[int, int, int]) -> tuple[struct.Struct, tuple[bytes, bytes]]:
    """A ``SensorBlock`` up to its first sample, and the bytes between the sample arrays (the
    next one's count and padding), for strings and arrays of these lengths."""
    layout = _Format()
    layout.add("iI", 8, 4)
    layout.string(frame_id_bytes)
    layout.add("QQdB", 25, 8)
    layout.string(scheme_bytes)
    layout.doubles_count(counts[0])
    between, offset = [], layout.offset + 8 * counts[0]
    for count in counts[1:]:
        gap = _Format(offset)
        gap.doubles_count(count)
        between.append(gap.struct().pack(count))
        offset = gap.offset + 8 * count
    return layout.struct(), tuple(between)


def write_sensor_block(frame_id: str, time_s: float, block: int, first_sample: int,
                       sample_time_s: float, mode: int, scheme: str, reference: np.ndarray,
                       actuator_v: np.ndarray, sensor_v: np.ndarray) -> bytes:
    """A ``SensorBlock`` as CDR bytes to publish, stamped ``time_s`` (as ``stamps.stamp``
    rounds it); the arrays are float64 numpy arrays."""
    frame_id_text, scheme_text = frame_id.encode("utf-8"), scheme.encode("utf-8")
    arrays = (reference, actuator_v, sensor_v)
    head, between = _sensor_struct(len(frame_id_text), len(scheme_text),
                                   tuple(a.size for a in arrays))
    sec, nanosec = stamp_parts(time_s)
    return b"".join((
        _ENCAPSULATION,
        head.pack(sec, nanosec, len(frame_id_text) + 1, frame_id_text, block, first_sample,
                  sample_time_s, mode, len(scheme_text) + 1, scheme_text, reference.size),
        reference.astype(_F64, copy=False).tobytes(), between[0],
        actuator_v.astype(_F64, copy=False).tobytes(), between[1],
        sensor_v.astype(_F64, copy=False).tobytes()))


def write_estimate(frame_id: str, time_s: float, block: int, mode: int, method: str,
                   converged: bool, omega_n_rad_s: float, sigma: float, zeta: float,
                   convergence_ratio: float, operation_time_s: float, restarts: int,
                   forgetting_factor: float, reason: str) -> bytes:
    """A ``ParameterEstimate`` as CDR bytes to publish, stamped ``time_s`` (as
    ``stamps.stamp`` rounds it)."""
    frame_id_text, method_text, reason_text = (frame_id.encode("utf-8"), method.encode("utf-8"),
                                               reason.encode("utf-8"))
    sec, nanosec = stamp_parts(time_s)
    return _ENCAPSULATION + _estimate_struct(len(frame_id_text), len(method_text),
                                             len(reason_text)).pack(
        sec, nanosec, len(frame_id_text) + 1, frame_id_text, block, mode,
        len(method_text) + 1, method_text, converged, omega_n_rad_s, sigma, zeta,
        convergence_ratio, operation_time_s, restarts, forgetting_factor, len(reason_text) + 1,
        reason_text)


@functools.lru_cache(maxsize=64)
def _mode_struct(frame_id_bytes: int, reason_bytes: int) -> struct.Struct:
    """The whole ``SupervisorMode`` as one ``struct`` layout, for strings of these lengths."""
    layout = _Format()
    layout.add("iI", 8, 4)
    layout.string(frame_id_bytes)
    layout.add("QB", 9, 8)
    layout.add("3d", 24, 8)
    layout.string(reason_bytes)
    return layout.struct()


def write_mode(frame_id: str, stamp_sec: int, stamp_nanosec: int, block: int, mode: int,
               closed_loop_observer: float, open_loop_observer: float,
               identification_std_v: float, reason: str) -> bytes:
    """A ``SupervisorMode`` as CDR bytes to publish, with the stamp it answers."""
    frame_id_text, reason_text = frame_id.encode("utf-8"), reason.encode("utf-8")
    return _ENCAPSULATION + _mode_struct(len(frame_id_text), len(reason_text)).pack(
        stamp_sec, stamp_nanosec, len(frame_id_text) + 1, frame_id_text, block, mode,
        closed_loop_observer, open_loop_observer, identification_std_v, len(reason_text) + 1,
        reason_text)
