"""Many CDR messages of one layout read at once, for the recording reader's busiest topics.

A run's sensor blocks all have the same byte layout (the same frame id, law name and block
size), and nearly all its estimates do (the same method, an empty reason). The layout of one
message, the offset of each field (:class:`Layout`), then reads every message of that length
whose length prefixes (of strings and arrays) are the same bytes as the first one's: the
messages as rows of a ``uint8`` matrix, each field a column slice viewed as its type. A
message whose prefixes differ is left to the caller's per-message decoder (``rows`` says which
were read). Strings are read as their distinct byte values, so a law that changes within a run
is read per block.

The offsets follow little-endian CDR as ``recording.py`` reads it: after the 4-byte
encapsulation header, every primitive aligned to its size from the start of the payload, a
string as a ``uint32`` length (with its NUL) and its bytes, a ``float64[]`` as a ``uint32``
count, aligned to 8 when it has elements, and its items.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from nanopos_common import cdr

__all__ = ["Field", "Layout", "sensor_layout", "estimate_layout", "read_batch", "Batch"]



class Field(NamedTuple):
    """A field at ``offset``: ``dtype`` (numpy) and ``count`` items, ``array`` for a sequence
    (read as ``(messages, count)``); ``"S"`` for a string of ``count`` bytes without its NUL."""

    offset: int
    dtype: str
    count: int = 1
    array: bool = False


class Layout(NamedTuple):
    """Where one message's fields are, and the byte ranges (length prefixes) that another
    message of the same length must share to have the same layout."""

    fields: dict
    prefixes: tuple     # (offset, size) ranges


class _Cursor:
    """Walks one message's bytes, recording each field's place."""

    def __init__(self, buf):
        cdr.check(buf)
        self.buf, self.pos = buf, 4
        self.fields: dict = {}
        self.prefixes: list = []

    def _align(self, size: int) -> None:
        self.pos += (4 - self.pos) % size   # the payload starts at byte 4

    def primitive(self, name: str, dtype: str) -> None:
        size = np.dtype(dtype).itemsize
        self._align(size)
        self.fields[name] = Field(self.pos, dtype)
        self.pos += size

    def _length(self) -> int:
        self._align(4)
        (n,) = cdr.U32.unpack_from(self.buf, self.pos)
        self.prefixes.append((self.pos, 4))
        self.pos += 4
        return n

    def string(self, name: str) -> None:
        n = self._length()
        self.fields[name] = Field(self.pos, "S", max(n - 1, 0))
        self.pos += n

    def float64s(self, name: str) -> None:
        n = self._length()
        if n:
            self._align(8)
        self.fields[name] = Field(self.pos, "<f8", n, array=True)
        self.pos += 8 * n

    def header(self) -> None:
        self.primitive("sec", "<i4")
        self.primitive("nanosec", "<u4")
        self.string("frame_id")

    def layout(self) -> Layout:
        if self.pos > len(self.buf):
            raise ValueError(f"message of {len(self.buf)} bytes ends inside its fields")
        return Layout(self.fields, tuple(self.prefixes))


def sensor_layout(buf) -> Layout:
    """A ``SensorBlock``'s fields (the layout ``recording._LAYOUTS["sensor"]`` checks)."""
    cursor = _Cursor(buf)
    cursor.header()
    for name, dtype in (("block", "<u8"), ("first_sample", "<u8"), ("sample_time_s", "<f8"),
                        ("mode", "u1")):
        cursor.primitive(name, dtype)
    cursor.string("scheme")
    for name in ("reference", "actuator_v", "sensor_v"):
        cursor.float64s(name)
    return cursor.layout()


def estimate_layout(buf) -> Layout:
    """A ``ParameterEstimate``'s fields (``recording._ESTIMATE``)."""
    cursor = _Cursor(buf)
    cursor.header()
    cursor.primitive("block", "<u8")
    cursor.primitive("mode", "u1")
    cursor.string("method")
    cursor.primitive("converged", "u1")
    for name in ("omega_n_rad_s", "sigma", "zeta", "convergence_ratio", "operation_time_s"):
        cursor.primitive(name, "<f8")
    cursor.primitive("restarts", "<u4")
    cursor.primitive("forgetting_factor", "<f8")
    cursor.string("reason")
    return cursor.layout()


class Batch(NamedTuple):
    """The fields of the messages ``rows`` (positions in the list given), each an array with
    one entry per message (``(messages, count)`` for an array field; strings as ``str``)."""

    rows: np.ndarray
    values: dict


def _strings(column: np.ndarray) -> list:
    """Each row's bytes as text, decoding each distinct value once."""
    if column.shape[1] == 0:
        return [""] * column.shape[0]
    keys = np.ascontiguousarray(column).view(f"V{column.shape[1]}").ravel()
    distinct, which = np.unique(keys, return_inverse=True)
    texts = [bytes(value).decode("utf-8") for value in distinct]
    return [texts[i] for i in which.ravel()]


def read_batch(messages: list, layout_of) -> Batch:
    """Read the messages (bytes of one length) that share the first one's layout.

    Parameters
    ----------
    messages : list of bytes
        CDR messages of the same type and length.
    layout_of : callable
        ``sensor_layout`` or ``estimate_layout``.

    Returns
    -------
    Batch
        The rows read and their fields; the rest are for a per-message decoder.

    Raises
    ------
    ValueError
        If the first message is not little-endian CDR or ends inside its fields.
    """
    layout = layout_of(messages[0])
    matrix = np.frombuffer(b"".join(messages), np.uint8).reshape(len(messages), -1)
    same = np.ones(len(messages), bool)
    for offset, size in layout.prefixes:
        same &= (matrix[:, offset:offset + size] == matrix[0, offset:offset + size]).all(axis=1)
    rows = np.flatnonzero(same)
    matrix = matrix[rows]
    values = {}
    for name, field in layout.fields.items():
        if field.dtype == "S":
            values[name] = _strings(matrix[:, field.offset:field.offset + field.count])
            continue
        size = np.dtype(field.dtype).itemsize * field.count
        column = np.ascontiguousarray(matrix[:, field.offset:field.offset + size])
        array = column.view(field.dtype)
        values[name] = array if field.array else array.ravel()
    return Batch(rows, values)
