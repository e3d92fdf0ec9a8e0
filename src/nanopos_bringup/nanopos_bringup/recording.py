"""One pass over a recording into typed per-axis records: :func:`read_recording`.

For each axis namespace (``/<axis>/<topic>`` with the graph's type, ``scenario.GRAPH_TOPICS``)
it gathers the rig's sensor blocks (the reference, actuator and sensor samples concatenated,
and per block its index, first sample, size, mode and law), the truth changes, the estimator's
answers, the controller's tunings, the supervisor's modes and the diagnostics statuses; for the
whole file the messages per topic, the last log time and whether the file was complete. The
launcher's summary (``summary``), ``nanopos report`` and ``nanopos identify`` read through it;
``nanopos replay`` walks the raw bytes with ``bag.BagReader`` and takes a sensor block's number
from :func:`sensor_block_number`.

The graph's messages are decoded straight from their CDR bytes (little-endian, each primitive
aligned to its size from the start of the payload; arrays by ``numpy.frombuffer``), several
times faster than rclpy's or ``mcap_ros2``'s deserialisation; sensor blocks and estimates,
most of a run, many at a time (``cdr_batches``; docs/performance.md). A channel
whose schema is not the layout the decoders read (a recording made with other message
definitions) is decoded by ``mcap_ros2`` instead, into the same records; ``fast=False`` does so
for every channel. ``tests/bringup/test_recording.py`` checks both against ``mcap_ros2``.
A stage's ``/<stage>/scan`` (the grating's height at the probe, ``ScanBlock``) is gathered
into a :class:`ScanRecording` per stage, decoded the same way.
``/clock``, ``scalars`` and any other topic are counted only.
"""
from __future__ import annotations

import dataclasses
import gc
import math
import pathlib
import struct
import typing
from typing import NamedTuple

import numpy as np
from mcap.exceptions import McapError
from mcap_ros2.decoder import DecoderFactory

from nanopos_common import cdr
from nanopos_common.stamps import seconds

from .bag import BagReader, RecordedChannel
from .cdr_batches import estimate_layout, read_batch, sensor_layout
from .message_definitions import definition_fields
from .scenario import GRAPH_TOPICS

__all__ = ["Stamp", "TruthRecord", "EstimateRecord", "TuningRecord", "ModeRecord",
           "StatusRecord", "AxisRecording", "ScanRecording", "Recording", "read_recording",
           "sensor_block_number", "DECODED_TOPICS"]

# the axis topics decoded; the others (``scalars``, the per-block reduction for live plotters)
# say nothing the sensor blocks do not
DECODED_TOPICS = ("sensor", "truth", "estimate", "tuning", "mode", "diagnostics")
SCAN_TYPE = "nanopos_interfaces/msg/ScanBlock"   # a stage's /<stage>/scan


class Stamp(NamedTuple):
    """A ``builtin_interfaces/Time`` read from CDR bytes (for ``stamps.seconds``)."""

    sec: int
    nanosec: int


class TruthRecord(NamedTuple):
    """A ``truth`` message: the plant's modes from ``first_sample`` on (ModalParameters)."""

    index: int               # position of the message in the recording, from 0
    time_s: float
    first_sample: int
    omega_n_rad_s: tuple
    zeta: tuple
    sigma: tuple
    static_gain: float
    reason: str


def _message_record(name: str, fields: type, doc: str) -> type:
    """A record type of a message: its position and time, then the message's fields as the
    ``cdr`` reader's ``fields`` reads them after the stamp (one list of a message's fields, the
    reader's)."""
    record = NamedTuple(name, [("index", int), ("time_s", float),
                               *list(typing.get_type_hints(fields).items())[2:]])
    record.__doc__ = doc
    return record


EstimateRecord = _message_record(
    "EstimateRecord", cdr.EstimateFields,
    "An ``estimate`` message (ParameterEstimate), or the estimate a tuning came from.")


class TuningRecord(NamedTuple):
    """A ``tuning`` message (ControllerTuning): gains by name, accepted or refused."""

    index: int
    time_s: float
    block: int
    scheme: str
    accepted: bool
    reason: str
    names: tuple
    values: tuple
    estimate: EstimateRecord


ModeRecord = _message_record("ModeRecord", cdr.ModeFields,
                             "A ``mode`` message (SupervisorMode).")


class StatusRecord(NamedTuple):
    """One status of a ``diagnostics`` message, at the message's stamp."""

    index: int
    time_s: float
    name: str
    level: int
    message: str
    hardware_id: str
    values: dict


def _empty(dtype) -> np.ndarray:
    return np.empty(0, dtype)


@dataclasses.dataclass
class AxisRecording:
    """What one axis namespace recorded. Per block (one entry per sensor block, in file
    order): ``block_index``, ``block_first_sample``, ``block_samples``, ``block_mode``,
    ``block_scheme``, ``block_time_s``; per sample: ``reference``, ``actuator_v``,
    ``sensor_v`` (the blocks' arrays concatenated)."""

    namespace: str
    sample_time_s: float = math.nan          # of the last block
    block_index: np.ndarray = dataclasses.field(default_factory=lambda: _empty(np.int64))
    block_first_sample: np.ndarray = dataclasses.field(default_factory=lambda: _empty(np.int64))
    block_samples: np.ndarray = dataclasses.field(default_factory=lambda: _empty(np.int64))
    block_mode: np.ndarray = dataclasses.field(default_factory=lambda: _empty(np.int64))
    block_scheme: list = dataclasses.field(default_factory=list)
    block_time_s: np.ndarray = dataclasses.field(default_factory=lambda: _empty(float))
    reference: np.ndarray = dataclasses.field(default_factory=lambda: _empty(float))
    actuator_v: np.ndarray = dataclasses.field(default_factory=lambda: _empty(float))
    sensor_v: np.ndarray = dataclasses.field(default_factory=lambda: _empty(float))
    truth: list = dataclasses.field(default_factory=list)         # TruthRecord
    estimates: list = dataclasses.field(default_factory=list)     # EstimateRecord
    tunings: list = dataclasses.field(default_factory=list)       # TuningRecord
    modes: list = dataclasses.field(default_factory=list)         # ModeRecord
    diagnostics: list = dataclasses.field(default_factory=list)   # StatusRecord

    @property
    def blocks(self) -> int:
        return int(self.block_index.size)

    @property
    def end_sample(self) -> int:
        """One past the last sample index recorded (0 without blocks)."""
        if not self.blocks:
            return 0
        return int(self.block_first_sample[-1] + self.block_samples[-1])

    @property
    def gaps(self) -> int:
        """Blocks whose first sample does not follow the previous block's last."""
        ends = self.block_first_sample[:-1] + self.block_samples[:-1]
        return int(np.count_nonzero(self.block_first_sample[1:] != ends))

    @property
    def sample_index(self) -> np.ndarray:
        """Each sample's index since the run's start."""
        starts = np.concatenate([[0], np.cumsum(self.block_samples)[:-1]])
        return (np.repeat(self.block_first_sample - starts, self.block_samples)
                + np.arange(self.sensor_v.size))

    def last_status(self, node: str, key: str | None = None) -> dict | None:
        """The values of the last diagnostics status named ``.../<node>`` (holding ``key``,
        when given); None when there is none."""
        suffix = f"/{node}"
        for status in reversed(self.diagnostics):
            if status.name.endswith(suffix) and (key is None or key in status.values):
                return status.values
        return None


@dataclasses.dataclass
class ScanRecording:
    """A stage's raster scan: the grating's height at the probe and the true positions, per
    sample, and the axes (namespaces) whose references are the commanded positions."""

    namespace: str
    axes: tuple[str, ...]
    first_sample: int
    height: np.ndarray
    position: np.ndarray               # (axes, samples)


@dataclasses.dataclass
class Recording:
    """A recording read in one pass."""

    path: pathlib.Path                 # the .mcap file
    axes: dict                         # namespace -> AxisRecording, by first message
    counts: dict                       # topic -> messages, by first message
    types: dict                        # topic -> pkg/msg/Type
    messages: int
    last_log_time_ns: int
    complete: bool
    problem: str
    scans: dict = dataclasses.field(default_factory=dict)   # stage namespace -> ScanRecording

    @property
    def last_time_s(self) -> float:
        return self.last_log_time_ns * 1e-9


# --- CDR (the walk through the bytes: nanopos_common.cdr) ----------------------------------
_SCAN_FIXED = struct.Struct("<QQd")       # block, first_sample, sample_time_s


def _header(buf, pos: int) -> tuple[float, int]:
    """A ``std_msgs/Header`` at ``pos``: its stamp in seconds, and the position after it."""
    sec, nanosec, pos = cdr.header(buf, pos)
    return seconds(Stamp(sec, nanosec)), pos


def sensor_block_number(data) -> int:
    """``block`` of a SensorBlock's CDR bytes."""
    cdr.check(data)
    _, pos = _header(data, 4)
    return cdr.fixed(cdr.U64, 8, data, pos)[0][0]


def _sensor(buf, index: int) -> tuple:
    """A SensorBlock: ``(time_s, block, first_sample, sample_time_s, mode, scheme, samples,
    reference, actuator_v, sensor_v)``, the arrays as their bytes (concatenated, then read
    by one ``numpy.frombuffer`` each, in ``_AxisBuilder.finish``)."""
    sec, nanosec, *fields, reference, actuator_v, sensor_v = cdr.sensor_block_parts(buf)
    return (seconds(Stamp(sec, nanosec)), *fields, len(sensor_v) // 8, reference, actuator_v,
            sensor_v)


def _truth(buf, index: int) -> TruthRecord:
    cdr.check(buf)
    time_s, pos = _header(buf, 4)
    (first,), pos = cdr.fixed(cdr.U64, 8, buf, pos)
    arrays = []
    for _ in range(3):
        values, pos = cdr.float64s(buf, pos)
        arrays.append(tuple(values.tolist()))
    (static_gain,), pos = cdr.fixed(cdr.F64, 8, buf, pos)
    return TruthRecord(index, time_s, first, *arrays, static_gain, cdr.string(buf, pos)[0])


def _estimate_at(buf, pos: int, index: int) -> tuple[EstimateRecord, int]:
    fields, pos = cdr.estimate_at(buf, pos)
    return EstimateRecord(index, seconds(Stamp(fields.stamp_sec, fields.stamp_nanosec)),
                          *fields[2:]), pos


def _estimate(buf, index: int) -> EstimateRecord:
    cdr.check(buf)
    return _estimate_at(buf, 4, index)[0]


def _tuning(buf, index: int) -> TuningRecord:
    cdr.check(buf)
    time_s, pos = _header(buf, 4)
    (block,), pos = cdr.fixed(cdr.U64, 8, buf, pos)
    scheme, pos = cdr.string(buf, pos)
    accepted = buf[pos] != 0
    reason, pos = cdr.string(buf, pos + 1)
    names, pos = cdr.strings(buf, pos)
    values, pos = cdr.float64s(buf, pos)
    estimate, _ = _estimate_at(buf, pos, index)
    return TuningRecord(index, time_s, block, scheme, accepted, reason, names,
                        tuple(values.tolist()), estimate)


def _mode(buf, index: int) -> ModeRecord:
    cdr.check(buf)
    time_s, pos = _header(buf, 4)
    (block, mode), pos = cdr.fixed(cdr.BLOCK_MODE, 8, buf, pos)
    observers, pos = cdr.fixed(cdr.MODE_FIXED, 8, buf, pos)
    return ModeRecord(index, time_s, block, mode, *observers, cdr.string(buf, pos)[0])


def _diagnostics(buf, index: int) -> list[StatusRecord]:
    cdr.check(buf)
    time_s, pos = _header(buf, 4)
    (count,), pos = cdr.fixed(cdr.U32, 4, buf, pos)
    statuses = []
    for _ in range(count):
        level = buf[pos]
        name, pos = cdr.string(buf, pos + 1)
        message, pos = cdr.string(buf, pos)
        hardware_id, pos = cdr.string(buf, pos)
        (pairs,), pos = cdr.fixed(cdr.U32, 4, buf, pos)
        values = {}
        for _ in range(pairs):
            key, pos = cdr.string(buf, pos)
            values[key], pos = cdr.string(buf, pos)
        statuses.append(StatusRecord(index, time_s, name, level, message, hardware_id, values))
    return statuses


# The fields the decoders above read, per section of a type's definition text: a channel
# whose schema differs is decoded by mcap_ros2 (``_from_message``).
_HEADER = {"std_msgs/Header": "builtin_interfaces/Time stamp; string frame_id",
           "builtin_interfaces/Time": "int32 sec; uint32 nanosec"}
_ESTIMATE = ("std_msgs/Header header; uint64 block; uint8 mode; string method; bool converged; "
             "float64 omega_n_rad_s; float64 sigma; float64 zeta; float64 convergence_ratio; "
             "float64 operation_time_s; uint32 restarts; float64 forgetting_factor; "
             "string reason")
_LAYOUTS = {
    "sensor": {"": "std_msgs/Header header; uint64 block; uint64 first_sample; "
                   "float64 sample_time_s; uint8 mode; string scheme; float64[] reference; "
                   "float64[] actuator_v; float64[] sensor_v"},
    "truth": {"": "std_msgs/Header header; uint64 first_sample; float64[] omega_n_rad_s; "
                  "float64[] zeta; float64[] sigma; float64 static_gain; string reason"},
    "estimate": {"": _ESTIMATE},
    "tuning": {"": "std_msgs/Header header; uint64 block; string scheme; bool accepted; "
                   "string reason; string[] names; float64[] values; "
                   "ParameterEstimate estimate",
               "nanopos_interfaces/ParameterEstimate": _ESTIMATE},
    "mode": {"": "std_msgs/Header header; uint64 block; uint8 mode; "
                 "float64 closed_loop_observer; float64 open_loop_observer; "
                 "float64 identification_std_v; string reason"},
    "scan": {"": "std_msgs/Header header; uint64 block; uint64 first_sample; "
                 "float64 sample_time_s; string[] axes; float64[] height; float64[] position"},
    "diagnostics": {"": "std_msgs/Header header; DiagnosticStatus[] status",
                    "diagnostic_msgs/DiagnosticStatus": "byte level; string name; "
                    "string message; string hardware_id; KeyValue[] values",
                    "diagnostic_msgs/KeyValue": "string key; string value"},
}


def _layout(sections: dict) -> dict:
    return {section: tuple(tuple(field.split()) for field in text.split("; "))
            for section, text in {**sections, **_HEADER}.items()}


_LAYOUT_FIELDS = {leaf: _layout(sections) for leaf, sections in _LAYOUTS.items()}


def _fast_decodable(leaf: str, channel: RecordedChannel) -> bool:
    """Whether the channel's schema has the fields the CDR decoder of ``leaf`` reads."""
    if channel.schema is None:
        return False
    found = definition_fields(bytes(channel.schema.data).decode("utf-8", "replace"))
    return all(found.get(section) == fields
               for section, fields in _LAYOUT_FIELDS[leaf].items())


# --- records from decoded messages (mcap_ros2) ---------------------------------------------


def _estimate_from(m, index: int) -> EstimateRecord:
    return EstimateRecord(index, seconds(m.header.stamp), m.block, m.mode, m.method,
                          bool(m.converged), m.omega_n_rad_s, m.sigma, m.zeta,
                          m.convergence_ratio, m.operation_time_s, m.restarts,
                          m.forgetting_factor, m.reason)


def _from_message(leaf: str, m, index: int):
    """The record (sensor: the tuple of ``_sensor``) of a message decoded by mcap_ros2."""
    if leaf == "sensor":
        return (seconds(m.header.stamp), m.block, m.first_sample, m.sample_time_s, m.mode,
                m.scheme, len(m.sensor_v), *(np.asarray(a, "<f8").tobytes()
                                             for a in (m.reference, m.actuator_v, m.sensor_v)))
    if leaf == "truth":
        return TruthRecord(index, seconds(m.header.stamp), m.first_sample,
                           *(tuple(float(v) for v in a) for a in (m.omega_n_rad_s, m.zeta,
                                                                   m.sigma)),
                           m.static_gain, m.reason)
    if leaf == "estimate":
        return _estimate_from(m, index)
    if leaf == "tuning":
        return TuningRecord(index, seconds(m.header.stamp), m.block, m.scheme,
                            bool(m.accepted), m.reason, tuple(m.names),
                            tuple(float(v) for v in m.values), _estimate_from(m.estimate, index))
    if leaf == "mode":
        return ModeRecord(index, seconds(m.header.stamp), m.block, m.mode,
                          m.closed_loop_observer, m.open_loop_observer, m.identification_std_v,
                          m.reason)
    time_s = seconds(m.header.stamp)
    return [StatusRecord(index, time_s, s.name, s.level if isinstance(s.level, int)
                         else s.level[0], s.message, s.hardware_id,
                         {kv.key: kv.value for kv in s.values}) for s in m.status]


# --- the pass ----------------------------------------------------------------------------

class _ScanMessage(NamedTuple):
    """The fields of a ScanBlock that ``_scan`` joins."""

    first_sample: int
    axes: tuple
    height: np.ndarray
    position: np.ndarray


def _scan_block(buf) -> _ScanMessage:
    cdr.check(buf)
    _, pos = _header(buf, 4)
    (_, first, _), pos = cdr.fixed(_SCAN_FIXED, 8, buf, pos)
    axes, pos = cdr.strings(buf, pos)
    height, pos = cdr.float64s(buf, pos)
    position, _ = cdr.float64s(buf, pos)
    return _ScanMessage(first, axes, height, position)


_FAST = {"sensor": _sensor, "truth": _truth, "estimate": _estimate, "tuning": _tuning,
         "mode": _mode, "diagnostics": _diagnostics}


class _AxisBuilder:
    """Gathers the messages of one axis namespace in file order. Sensor blocks and estimates
    read by the CDR decoders are kept as bytes (``defer``) and read many at a time at the end
    (``cdr_batches``); a message whose layout differs from its batch's is read on its own."""

    def __init__(self, namespace: str):
        self.axis = AxisRecording(namespace)
        self.blocks: list[tuple] = []          # sensor records of mcap_ros2-decoded channels
        self.deferred: dict[str, list] = {"sensor": [], "estimate": []}   # (index, bytes)

    def add(self, leaf: str, record) -> None:
        if self.deferred.get(leaf):   # another channel of the topic: keep the file's order
            self._decode_one_by_one(leaf)
        if leaf == "sensor":
            self.blocks.append(record)
        elif leaf == "diagnostics":
            self.axis.diagnostics.extend(record)
        else:
            getattr(self.axis, _LISTS[leaf]).append(record)

    def defer(self, leaf: str, index: int, data: bytes) -> None:
        self.deferred[leaf].append((index, data))

    def _decode_one_by_one(self, leaf: str, topic: str = "", path=None) -> None:
        """The deferred messages of ``leaf`` decoded on their own, in order; one that does not
        decode is named with ``topic`` and its place in the file ``path``."""
        deferred, self.deferred[leaf] = self.deferred[leaf], []
        for index, data in deferred:
            try:
                record = _FAST[leaf](data, index)
            except (struct.error, ValueError, IndexError) as err:
                raise ValueError(f"recording {path}: message {index} ({topic}) does not "
                                 f"decode: {err}") from None
            self.add(leaf, record)

    def finish(self) -> AxisRecording:
        """The axis's recording; ``_BatchError`` if a batch does not decode (``_finished``
        then decodes its messages one by one)."""
        axis = self.axis
        try:
            if self.deferred["estimate"]:
                axis.estimates += _estimates_of(self.deferred["estimate"])
                self.deferred["estimate"] = []
            if self.deferred["sensor"] and not self.blocks:
                _blocks_of(axis, self.deferred["sensor"])
                return axis
        except (struct.error, ValueError, IndexError) as err:
            raise _BatchError(str(err)) from None
        self._decode_one_by_one("sensor")
        blocks = self.blocks
        axis.block_time_s = np.array([b[0] for b in blocks], float)
        axis.block_index = np.array([b[1] for b in blocks], np.int64)
        axis.block_first_sample = np.array([b[2] for b in blocks], np.int64)
        axis.block_mode = np.array([b[4] for b in blocks], np.int64)
        axis.block_scheme = [b[5] for b in blocks]
        axis.block_samples = np.array([b[6] for b in blocks], np.int64)
        if blocks:
            axis.sample_time_s = blocks[-1][3]
        for i, name in enumerate(("reference", "actuator_v", "sensor_v")):
            setattr(axis, name, np.frombuffer(b"".join([b[7 + i] for b in blocks]), "<f8")
                    .astype(float))
        return axis


class _BatchError(ValueError):
    """A deferred message did not decode; the reader decodes them one by one to name it."""


def _by_length(deferred: list) -> list[np.ndarray]:
    """Positions in ``deferred``, in order, grouped by message length."""
    lengths = np.fromiter((len(data) for _, data in deferred), np.int64, len(deferred))
    order = np.argsort(lengths, kind="stable")
    _, starts = np.unique(lengths[order], return_index=True)
    return np.split(order, starts[1:])


def _read_groups(deferred: list, layout_of, decode_one):
    """``(batches, singles)``: for each length, the batch of the messages that share its
    first one's layout, as ``(positions, values)``; and the others decoded one by one, as
    ``(position, record)``."""
    batches, singles = [], []
    for positions in _by_length(deferred):
        batch = read_batch([deferred[p][1] for p in positions.tolist()], layout_of)
        batches.append((positions[batch.rows], batch.values))
        left = np.setdiff1d(np.arange(positions.size), batch.rows, assume_unique=True)
        singles += [(int(positions[i]), decode_one(*deferred[positions[i]][::-1]))
                    for i in left]
    return batches, singles


def _stamp_seconds(values: dict) -> np.ndarray:
    """``seconds`` of each message's header stamp, as ``stamps.seconds`` computes it."""
    return values["sec"].astype(float) + values["nanosec"] * 1e-9


def _estimates_of(deferred: list) -> list:
    """The deferred estimates as records, in file order."""
    batches, singles = _read_groups(deferred, estimate_layout, _estimate)
    records: list = [None] * len(deferred)
    for positions, v in batches:
        columns = zip([deferred[p][0] for p in positions], _stamp_seconds(v).tolist(),
                      v["block"].tolist(), v["mode"].tolist(), v["method"],
                      (v["converged"] != 0).tolist(), v["omega_n_rad_s"].tolist(),
                      v["sigma"].tolist(), v["zeta"].tolist(), v["convergence_ratio"].tolist(),
                      v["operation_time_s"].tolist(), v["restarts"].tolist(),
                      v["forgetting_factor"].tolist(), v["reason"])
        for position, fields in zip(positions.tolist(), columns):
            records[position] = EstimateRecord._make(fields)
    for position, record in singles:
        records[position] = record
    return records


def _blocks_of(axis: AxisRecording, deferred: list) -> None:
    """The deferred sensor blocks into the axis's per-block arrays and samples."""
    batches, singles = _read_groups(deferred, sensor_layout, _sensor)
    n = len(deferred)
    time_s, sample_time_s = np.empty(n), np.empty(n)
    index, first, mode, samples = (np.empty(n, np.int64) for _ in range(4))
    scheme: list = [None] * n
    for positions, v in batches:
        time_s[positions], sample_time_s[positions] = _stamp_seconds(v), v["sample_time_s"]
        index[positions], first[positions] = v["block"], v["first_sample"]
        mode[positions], samples[positions] = v["mode"], v["sensor_v"].shape[1]
        for position, text in zip(positions.tolist(), v["scheme"]):
            scheme[position] = text
    for position, b in singles:
        time_s[position], index[position], first[position], sample_time_s[position] = b[:4]
        mode[position], scheme[position], samples[position] = b[4:7]
    starts = np.concatenate([[0], np.cumsum(samples)[:-1]])
    arrays = {name: np.empty(int(samples.sum())) for name in
              ("reference", "actuator_v", "sensor_v")}
    for positions, v in batches:
        at = starts[positions][:, None] + np.arange(v["sensor_v"].shape[1])
        for name, out in arrays.items():
            out[at] = v[name]
    for position, b in singles:
        at = slice(starts[position], starts[position] + samples[position])
        for i, out in enumerate(arrays.values()):
            out[at] = np.frombuffer(b[7 + i], "<f8")
    axis.block_time_s, axis.block_index, axis.block_first_sample = time_s, index, first
    axis.block_mode, axis.block_scheme, axis.block_samples = mode, scheme, samples
    axis.sample_time_s = float(sample_time_s[-1])
    for name, out in arrays.items():
        setattr(axis, name, out)


_LISTS = {"truth": "truth", "estimate": "estimates", "tuning": "tunings", "mode": "modes"}


def _decoder(leaf: str, channel: RecordedChannel, fast: bool):
    """``f(data, index) -> record`` for the channel of an axis topic ``leaf``."""
    if fast and _fast_decodable(leaf, channel):
        return _FAST[leaf]
    decode = DecoderFactory().decoder_for(channel.message_encoding, channel.schema)
    if decode is None:
        raise ValueError(f"{channel.topic}: no cdr encoding and ros2msg schema to decode it by")
    return lambda data, index: _from_message(leaf, decode(bytes(data)), index)


def read_recording(recording: pathlib.Path | str, *, fast: bool = True) -> Recording:
    """Read a recording (its folder or its ``.mcap`` file) in one pass.

    Parameters
    ----------
    recording : path
        A recording folder or a ``.mcap`` file (``bag.resolve_recording`` takes a run
        folder to its recording).
    fast : bool
        Decode the graph's messages from their CDR bytes (False: all through ``mcap_ros2``).

    Returns
    -------
    Recording
        A file cut short is read up to its last complete message (``complete`` False,
        ``problem`` saying where it ended).

    Raises
    ------
    ValueError
        No such file or folder, a folder without a ``.mcap`` file, or a message of an axis
        topic that does not decode (named with its topic and position).
    """
    # the records hold no cycles: the cyclic collector's passes over the hundreds of
    # thousands made here took 40 % of a long run's read (docs/performance.md)
    collecting = gc.isenabled()
    gc.disable()
    try:
        return _read(BagReader(recording), fast)
    finally:
        if collecting:
            gc.enable()


def _read(reader: BagReader, fast: bool) -> Recording:
    """The one pass of ``read_recording``."""
    builders: dict[str, _AxisBuilder] = {}
    counts: dict[str, int] = {}
    types: dict[str, str] = {}
    handlers: dict[int, tuple] = {}
    scans: dict[str, list] = {}
    last_ns = 0
    for channel, log_ns, data in reader.raw():
        if log_ns > last_ns:
            last_ns = log_ns
        if channel.type == SCAN_TYPE:
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            types.setdefault(channel.topic, channel.type)
            if channel.id not in handlers:
                handlers[channel.id] = (None, "scan", _scan_decoder(channel, fast, reader))
            try:
                message = handlers[channel.id][2](data)
            except (struct.error, ValueError, IndexError, AttributeError, McapError) as err:
                raise ValueError(f"recording {reader.path}: message {reader.count - 1} "
                                 f"({channel.topic}) does not decode: {err}") from None
            scans.setdefault(channel.topic.rpartition("/")[0] or "/", []).append(message)
            continue
        handler = handlers.get(channel.id)
        if handler is None:
            try:
                handler = handlers[channel.id] = _handler(channel, builders, fast)
            except (McapError, ValueError) as err:
                raise ValueError(f"recording {reader.path}: {err}") from None
            types.setdefault(channel.topic, channel.type)
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        builder, leaf, decode = handler
        if decode is not None:
            index = reader.count - 1
            if leaf in builder.deferred and decode is _FAST[leaf]:
                builder.defer(leaf, index, bytes(data))
                continue
            try:
                record = decode(data, index)
            except (struct.error, ValueError, IndexError, AttributeError, McapError) as err:
                raise ValueError(f"recording {reader.path}: message {index} ({channel.topic}) "
                                 f"does not decode: {err}") from None
            builder.add(leaf, record)
    return Recording(reader.path, {ns: _finished(b, ns, reader.path)
                                   for ns, b in builders.items()}, counts, types,
                     reader.count, last_ns, reader.complete, reader.problem,
                     {ns: _scan(ns, messages) for ns, messages in scans.items()})


def _finished(builder: _AxisBuilder, namespace: str, path) -> AxisRecording:
    """``builder.finish()``; if a batch does not decode, its messages one by one, the first
    that does not named with its topic and place in the file."""
    try:
        return builder.finish()
    except _BatchError:
        for leaf in builder.deferred:
            builder._decode_one_by_one(leaf, f"{namespace.rstrip('/')}/{leaf}", path)
        return builder.finish()


def _scan_decoder(channel: RecordedChannel, fast: bool, reader: BagReader):
    """``f(data) -> _ScanMessage`` (or an mcap_ros2 message with the same fields)."""
    if fast and _fast_decodable("scan", channel):
        return _scan_block
    decode = DecoderFactory().decoder_for(channel.message_encoding, channel.schema)
    if decode is None:
        raise ValueError(f"recording {reader.path}: {channel.topic}: no cdr encoding and "
                         "ros2msg schema to decode it by")
    return lambda data: decode(bytes(data))


def _scan(namespace: str, messages: list) -> ScanRecording:
    """The scan blocks of a stage at their samples from the first one; a sample no recorded
    block holds is NaN."""
    messages = sorted(messages, key=lambda m: m.first_sample)
    axes = tuple(f"/{a}" for a in messages[0].axes)
    first = int(messages[0].first_sample)
    end = max(int(m.first_sample) + len(m.height) for m in messages)
    height = np.full(end - first, np.nan)
    position = np.full((len(axes), end - first), np.nan)
    for m in messages:
        at = slice(int(m.first_sample) - first, int(m.first_sample) - first + len(m.height))
        height[at] = np.asarray(m.height, float)
        position[:, at] = np.asarray(m.position, float).reshape(len(axes), -1)
    return ScanRecording(namespace, axes, first, height, position)


def _handler(channel: RecordedChannel, builders: dict, fast: bool) -> tuple:
    """``(axis builder, leaf, decoder)`` of a channel; the decoder None for the topics only
    counted."""
    namespace, _, leaf = channel.topic.rpartition("/")
    if leaf not in DECODED_TOPICS or GRAPH_TOPICS[leaf] != channel.type:
        return None, leaf, None
    namespace = namespace or "/"
    builder = builders.setdefault(namespace, _AxisBuilder(namespace))
    return builder, leaf, _decoder(leaf, channel, fast)
