"""Simulation time as ROS ``builtin_interfaces/Time`` stamps (every node stamps from the data's
sample times, never from a clock)."""
from __future__ import annotations

from builtin_interfaces.msg import Time

__all__ = ["stamp", "stamp_from_ns", "stamp_parts", "seconds"]


def stamp_from_ns(time_ns: int) -> Time:
    """``time_ns`` nanoseconds (>= 0) as a stamp."""
    return Time(sec=time_ns // 1_000_000_000, nanosec=time_ns % 1_000_000_000)


def _nanoseconds(time_s: float) -> int:
    return int(round(time_s * 1e9))


def stamp(time_s: float) -> Time:
    """``time_s`` seconds (>= 0), rounded to the nanosecond, as a stamp."""
    return stamp_from_ns(_nanoseconds(time_s))


def stamp_parts(time_s: float) -> tuple[int, int]:
    """``(sec, nanosec)`` of ``time_s`` seconds (>= 0), rounded as ``stamp`` rounds them (for
    messages written as bytes, ``cdr``)."""
    return divmod(_nanoseconds(time_s), 1_000_000_000)


def seconds(time_stamp) -> float:
    """A stamp (``builtin_interfaces/Time``, or a decoded one with ``sec`` and ``nanosec``) in
    seconds."""
    return time_stamp.sec + time_stamp.nanosec * 1e-9
