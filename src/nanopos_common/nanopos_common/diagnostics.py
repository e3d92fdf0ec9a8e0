"""Diagnostics every node publishes: one DiagnosticStatus of key/value pairs."""
from __future__ import annotations

from typing import Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ["diagnostic_array"]


def diagnostic_array(stamp, name: str, values: Mapping[str, object], *, message: str = "",
                     level: bytes = DiagnosticStatus.OK, hardware_id: str = "") -> DiagnosticArray:
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])
    array = DiagnosticArray(status=[status])
    array.header.stamp = stamp
    return array
