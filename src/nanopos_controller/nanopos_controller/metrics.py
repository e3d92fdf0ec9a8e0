"""Tracking metrics: seed 000 Table III (ISE, IAE, ITAE) and seed 001 eqs. 14-15 (e_m, e_rms;
the delayed-reference k* of eq. 16 is applied by the caller).

All take the error samples ``e`` and the sample time; integrals are rectangle sums
(``sum(...) * T``), the discrete form of the paper's integrals over the record.
"""
from __future__ import annotations

import numpy as np

__all__ = ["ise", "iae", "itae", "rms", "max_abs"]


def ise(error, sample_time_s: float) -> float:
    """Integral of squared error, ``int e^2 dt`` (seed 000, Table III)."""
    e = np.asarray(error, float)
    return float(np.sum(e * e) * sample_time_s)


def iae(error, sample_time_s: float) -> float:
    """Integral of absolute error, ``int |e| dt`` (seed 000, Table III)."""
    return float(np.sum(np.abs(np.asarray(error, float))) * sample_time_s)


def itae(error, sample_time_s: float, start_s: float = 0.0) -> float:
    """Integral of time-weighted absolute error, ``int t |e| dt`` with ``t`` from the start of
    the window at ``start_s`` (seed 000, Table III)."""
    e = np.abs(np.asarray(error, float))
    t = start_s + np.arange(e.size) * sample_time_s
    return float(np.sum(t * e) * sample_time_s)


def rms(error) -> float:
    """Root-mean-square error (seed 001, eq. 15: e_rms)."""
    e = np.asarray(error, float)
    return float(np.sqrt(np.mean(e * e))) if e.size else float("nan")


def max_abs(error) -> float:
    """Largest absolute error (seed 001, eq. 14: e_m)."""
    e = np.asarray(error, float)
    return float(np.max(np.abs(e))) if e.size else float("nan")
