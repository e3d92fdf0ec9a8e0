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
that move every alignment. The reading steps (``check``, ``fixed``, ``header``, ``string``,
``float64s``, ...) and the fixed layouts are also what the recording reader
(``nanopos_bringup.recording``) decodes every message of a recording with: one walk through
the bytes for the nodes and for the reports.
"""
from __future__ import annotations

import functools
import struct
from typing import NamedTuple

import numpy as np

from .stamps import stamp_parts

__all__ = ["SensorBlockFields", "EstimateFields", "ModeFields", "read_sensor_block",
           "write_sensor_block", "sensor_block_parts", "read_estimate",
           "estimate_block_converged", "write_estimate", "read_mode", "write_mode", "check",
           "fixed", "header", "string", "strings", "float64_bytes", "float64s", "estimate_at",
           "U32", "U64", "F64", "HEADER_HEAD", "SENSOR_FIXED", "BLOCK_MODE", "ESTIMATE_FIXED",
           "MODE_FIXED"]

_ENCAPSULATION = b"\x00\x01\x00\x00"

# Positions count from the start of the bytes; the payload starts at byte 4, a multiple of 8
# less 4, so that a primitive of size n sits at a position p with (p - 4) % n == 0, and
# ``p + (4 - p) % n`` is the first such position from p.
U32, U64, F64 = struct.Struct("<I"), struct.Struct("<Q"), struct.Struct("<d")
HEADER_HEAD = struct.Struct("<iII")       # stamp sec, nanosec; frame_id length
SENSOR_FIXED = struct.Struct("<QQdB3xI")  # block, first_sample, sample_time_s, mode; scheme length
BLOCK_MODE = struct.Struct("<QB")         # block, mode (of an estimate, of a mode)
ESTIMATE_FIXED = struct.Struct("<5dI")    # omega, sigma, zeta, ratio, operation time; restarts
MODE_FIXED = struct.Struct("<3d")         # the two observers, identification noise


class SensorBlockFields(NamedTuple):
    """A sensor block as read (the header's frame id skipped): the sample arrays are aligned,
    writable copies."""

    stamp_sec: int
    stamp_nanosec: int
    block: int
    first_sample: int
    sample_time_s: float
    mode: int
    scheme: str
    reference: np.ndarray
    actuator_v: np.ndarray
    sensor_v: np.ndarray


class EstimateFields(NamedTuple):
    """A parameter estimate as read (the fields of ``ParameterEstimate.msg`` in its order, the
    header's frame id skipped)."""

    stamp_sec: int
    stamp_nanosec: int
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
    """A supervisor's mode as read (the fields of ``SupervisorMode.msg`` in its order, the
    header's frame id skipped)."""

    stamp_sec: int
    stamp_nanosec: int
    block: int
    mode: int
    closed_loop_observer: float
    open_loop_observer: float
    identification_std_v: float
    reason: str


# --- reading: a position walked through the bytes ------------------------------------------
def check(data) -> None:
    """Refuse bytes that are not little-endian plain CDR (what every Jazzy RMW writes for ROS
    types on a little-endian host), naming their encapsulation."""
    if len(data) < 4 or data[0] != 0 or data[1] != 1:
        raise ValueError(f"message is not little-endian plain CDR (encapsulation "
                         f"{bytes(data[:4]).hex()}): nanopos_common.cdr reads only that")


def fixed(layout: struct.Struct, alignment: int, data, pos: int) -> tuple[tuple, int]:
    """``layout``'s values at the first position from ``pos`` aligned to ``alignment``, and
    the position after them."""
    pos += (4 - pos) % alignment
    return layout.unpack_from(data, pos), pos + layout.size


def header(data, pos: int) -> tuple[int, int, int]:
    """A ``std_msgs/Header`` at ``pos``: its stamp's ``sec`` and ``nanosec`` (the frame id
    skipped), and the position after it."""
    pos += (4 - pos) % 4
    sec, nanosec, length = HEADER_HEAD.unpack_from(data, pos)
    return sec, nanosec, pos + 12 + length


def string(data, pos: int) -> tuple[str, int]:
    pos += (4 - pos) % 4
    (length,) = U32.unpack_from(data, pos)
    return str(data[pos + 4:pos + 3 + length], "utf-8"), pos + 4 + length


def strings(data, pos: int) -> tuple[tuple, int]:
    pos += (4 - pos) % 4
    (count,) = U32.unpack_from(data, pos)
    pos += 4
    out = []
    for _ in range(count):
        text, pos = string(data, pos)
        out.append(text)
    return tuple(out), pos


def float64_bytes(data, pos: int) -> tuple:
    """A ``float64[]`` at ``pos``: its length, its items' bytes (a slice of ``data``) and the
    position after."""
    pos += (4 - pos) % 4
    (count,) = U32.unpack_from(data, pos)
    pos += 4
    if count:
        pos += (4 - pos) % 8
    return count, data[pos:pos + 8 * count], pos + 8 * count


def float64s(data, pos: int) -> tuple[np.ndarray, int]:
    """A ``float64[]`` at ``pos`` as a read-only view of the bytes, and the position after."""
    count, items, pos = float64_bytes(data, pos)
    return np.frombuffer(items, "<f8", count), pos


def sensor_block_parts(data) -> tuple:
    """A serialised ``SensorBlock`` as ``(sec, nanosec, block, first_sample, sample_time_s,
    mode, scheme, reference, actuator_v, sensor_v)``, each sample array as its bytes (slices
    of ``data``)."""
    check(data)
    sec, nanosec, pos = header(data, 4)
    (block, first_sample, sample_time_s, mode, length), pos = fixed(SENSOR_FIXED, 8, data, pos)
    scheme, pos = str(data[pos:pos + length - 1], "utf-8"), pos + length
    _, reference, pos = float64_bytes(data, pos)
    _, actuator_v, pos = float64_bytes(data, pos)
    _, sensor_v, _ = float64_bytes(data, pos)
    return (sec, nanosec, block, first_sample, sample_time_s, mode, scheme, reference,
            actuator_v, sensor_v)


def read_sensor_block(data) -> SensorBlockFields:
    """The fields of a serialised ``SensorBlock`` (what a ``raw=True`` subscription gives)."""
    *scalars, reference, actuator_v, sensor_v = sensor_block_parts(data)
    return SensorBlockFields(*scalars, *(np.frombuffer(items, "<f8").copy()
                                         for items in (reference, actuator_v, sensor_v)))


def estimate_at(data, pos: int) -> tuple[EstimateFields, int]:
    """A ``ParameterEstimate`` at ``pos`` (alone, or inside a ``ControllerTuning``), and the
    position after it."""
    sec, nanosec, pos = header(data, pos)
    (block, mode), pos = fixed(BLOCK_MODE, 8, data, pos)
    method, pos = string(data, pos)
    converged = data[pos] != 0
    (omega, sigma, zeta, ratio, operation_s, restarts), pos = fixed(ESTIMATE_FIXED, 8, data,
                                                                    pos + 1)
    (forgetting_factor,), pos = fixed(F64, 8, data, pos)
    reason, pos = string(data, pos)
    return EstimateFields(sec, nanosec, block, mode, method, converged, omega, sigma, zeta,
                          ratio, operation_s, restarts, forgetting_factor, reason), pos


def read_estimate(data) -> EstimateFields:
    """The fields of a serialised ``ParameterEstimate``."""
    check(data)
    return estimate_at(data, 4)[0]


def estimate_block_converged(data) -> tuple[int, bool]:
    """``(block, converged)`` of a serialised ``ParameterEstimate``, all that the rig's lockstep
    and the controller's first look need (0.75 us a message here, ``read_estimate`` 2.6 us)."""
    check(data)
    _, _, pos = header(data, 4)
    (block, _), pos = fixed(BLOCK_MODE, 8, data, pos)
    pos += (4 - pos) % 4
    (length,) = U32.unpack_from(data, pos)
    return block, data[pos + 4 + length] != 0


def read_mode(data) -> ModeFields:
    """The fields of a serialised ``SupervisorMode``."""
    check(data)
    sec, nanosec, pos = header(data, 4)
    (block, mode), pos = fixed(BLOCK_MODE, 8, data, pos)
    observers, pos = fixed(MODE_FIXED, 8, data, pos)
    return ModeFields(sec, nanosec, block, mode, *observers, string(data, pos)[0])


# --- writing: one struct layout per message shape ------------------------------------------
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
        reference.astype("<f8", copy=False).tobytes(), between[0],
        actuator_v.astype("<f8", copy=False).tobytes(), between[1],
        sensor_v.astype("<f8", copy=False).tobytes()))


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
