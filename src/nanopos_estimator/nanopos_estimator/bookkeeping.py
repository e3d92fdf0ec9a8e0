"""The bookkeeping the two estimators share, apart from their mathematics.

Both the algebraic estimator (``algebraic.py``) and the RLS trackers (``rls.py``) keep, besides
their own numbers, an integer state of the same layout: three slots of their own, then the
slots below, which record the samples seen and every restart by cause. This module holds that
layout, the cause table, the restart bookkeeping built on it (``RestartBookkeeping``:
``restarts``, ``restart_counts``, ``samples_seen``, ``last_reset_reason``, the tail of
``reset``), the check of a block's arrays (``block_arrays``) and ``kernel``, the numba settings
of both estimators' per-sample code (``nanopos_common.jit`` with ``error_model="numpy"``, so
that a division by zero gives inf/NaN, which the kernels test for, instead of raising).

A restart is what each estimator calls a re-initiation or a closed check window; causes 0, 4
and 5 (``accepted``, ``non_finite``, ``requested``) mean the same in both, causes 1-3 are each
estimator's own (``cause_table``).
"""
from __future__ import annotations

import numpy as np

from nanopos_common.jit import jit

__all__ = ["kernel", "cause_table", "block_arrays", "RestartBookkeeping",
           "OWN_SLOTS", "INVALID", "SAMPLE", "LAST_CAUSE", "LAST_SAMPLE", "COUNTS",
           "N_CAUSES", "N_INT_STATE", "ACCEPTED", "OWN_CAUSES", "NON_FINITE", "REQUESTED"]

kernel = jit(error_model="numpy")
"""The decorator of every per-sample function of the estimators."""

# Integer state layout.
OWN_SLOTS = 3        # slots 0..2 belong to the estimator (window position, history, ...)
INVALID = 3          # 1 while the input is non-finite
SAMPLE = 4           # index of the next sample since the start of the data
LAST_CAUSE = 5       # cause of the last restart other than an accepted estimate (-1: none)
LAST_SAMPLE = 6      # sample index of that restart
COUNTS = 7           # restarts by cause, one slot per cause
N_CAUSES = 6
N_INT_STATE = COUNTS + N_CAUSES

# Causes of a restart (indices into the counts).
ACCEPTED = 0
OWN_CAUSES = (1, 2, 3)
NON_FINITE = 4
REQUESTED = 5


def cause_table(first: str, second: str, third: str) -> tuple[str, ...]:
    """The names of the causes, index by index, with an estimator's own three."""
    return ("accepted", first, second, third, "non_finite", "requested")


@kernel
def next_sample(istate):
    """The index of the sample being processed; counts it."""
    sample = istate[SAMPLE]
    istate[SAMPLE] = sample + 1
    return sample


@kernel
def starts_invalid_run(istate):
    """Mark the input non-finite; true at the first sample of a run of non-finite samples (the
    one run is one ``non_finite`` restart)."""
    if istate[INVALID] != 0:
        return False
    istate[INVALID] = 1
    return True


@kernel
def count_restart(istate, cause, sample):
    """Count a restart of ``cause`` at ``sample``; remember it unless it is ``ACCEPTED``."""
    if cause != ACCEPTED:
        istate[LAST_CAUSE] = cause
        istate[LAST_SAMPLE] = sample
    istate[COUNTS + cause] += 1


def block_arrays(u, y) -> tuple[np.ndarray, np.ndarray]:
    """``u`` and ``y`` as contiguous float arrays, or a ``ValueError`` unless they are 1-D and
    of equal length."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    if u.ndim != 1 or y.ndim != 1 or u.shape != y.shape:
        raise ValueError(f"u and y must be 1-D arrays of equal length, got shapes "
                         f"{u.shape} and {y.shape}")
    return u, y


class RestartBookkeeping:
    """Restarts by cause and samples seen, read from the shared integer state ``_istate``.

    A subclass sets ``CAUSES`` (``cause_table``), calls ``_start_bookkeeping`` before its
    kernel first runs, and says what its own causes and ``non_finite`` mean in
    ``_describe_restart``.
    """

    CAUSES: tuple[str, ...] = ()
    sample_time_s: float

    def _start_bookkeeping(self) -> None:
        self._istate = np.zeros(N_INT_STATE, dtype=np.int64)
        self._istate[LAST_CAUSE] = -1
        self._reset_reason = ""

    @property
    def restarts(self) -> int:
        """Restarts so far, whatever their cause (see ``restart_counts``)."""
        return sum(self._istate[COUNTS:COUNTS + N_CAUSES].tolist())   # numpy's sum: 3x slower

    @property
    def restart_counts(self) -> dict[str, int]:
        """Restarts by cause (the names of ``CAUSES``)."""
        return {name: int(self._istate[COUNTS + i]) for i, name in enumerate(self.CAUSES)}

    @property
    def samples_seen(self) -> int:
        return int(self._istate[SAMPLE])

    @property
    def last_reset_reason(self) -> str:
        """Why the estimator last restarted other than after an accepted estimate; empty if it
        never did."""
        cause = int(self._istate[LAST_CAUSE])
        if cause == REQUESTED:
            return self._reset_reason
        if cause < 0:
            return ""
        sample = int(self._istate[LAST_SAMPLE])
        return self._describe_restart(cause, sample, sample * self.sample_time_s)

    def _describe_restart(self, cause: int, sample: int, t_s: float) -> str:
        raise NotImplementedError

    def _count_reset(self, reason: str) -> None:
        """The tail of ``reset``: a ``requested`` restart now, the input taken as finite."""
        self._istate[INVALID] = 0
        self._istate[LAST_CAUSE] = REQUESTED
        self._istate[LAST_SAMPLE] = self._istate[SAMPLE]
        self._istate[COUNTS + REQUESTED] += 1
        self._reset_reason = reason or "reset requested"
