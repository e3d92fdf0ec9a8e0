"""An estimator's answer to each of the rig's blocks, as the estimator node gives it, no ROS.

``BlockEstimator.answer(block)`` takes one sensor block and returns the one ``Answer`` the node
publishes for it (the node and ``nanopos_bringup.pipeline`` both use it). It re-initiates the
estimator on a gap in ``first_sample``, on a change of ``mode``, on a block whose arrays differ
in length (or are empty), and on ``reset``; the estimator itself re-initiates on non-finite
samples. An accepted estimate that is not finite and positive is never reported as converged.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, NamedTuple

import numpy as np

from .methods import make_estimator

__all__ = ["Answer", "BlockEstimator"]

# Re-initiations that are part of normal running and not worth a reason: after an accepted
# estimate, and the RLS trackers' check windows that did not settle (one every 5 ms).
_ROUTINE_RESTARTS = {"accepted", "unsettled"}


class Answer(NamedTuple):
    """One block's answer (a tuple: built every block, where a frozen dataclass takes 4 us)."""

    block: int
    end_time_s: float          # simulation time at the end of the block
    converged: bool
    omega_n_rad_s: float
    sigma: float
    zeta: float
    convergence_ratio: float
    operation_time_s: float
    restarts: int
    reason: str
    gap: bool = False
    mode: int = 0
    forgetting_factor: float = 1.0


class BlockEstimator:
    """The estimator of ``method`` (a name of ``methods.METHODS``) with ``settings``, fed
    sensor blocks in order."""

    def __init__(self, method: str, settings: Mapping[str, Any]):
        self.method = method
        self.settings = dict(settings)
        self.estimator = None
        self.sample_time_s = math.nan
        self.expected_sample: int | None = None
        self.mode: int | None = None
        self.pending_reason = ""
        self.restarts_before = 0
        self.counts = {"blocks": 0, "converged": 0, "gaps": 0, "bad_blocks": 0,
                       "refused_nonfinite": 0}

    def reset(self, reason: str) -> None:
        """Re-initiate before the next block."""
        if self.estimator is not None:
            self.restarts_before += self.estimator.restarts + 1
        self.estimator = None
        self.pending_reason = reason

    def _ensure(self, sample_time_s: float) -> None:
        if self.estimator is None or sample_time_s != self.sample_time_s:
            self.estimator = make_estimator(self.method, self.settings, sample_time_s)
            self.sample_time_s = sample_time_s
            self._restart_counts = self.estimator.restart_counts

    def answer(self, block: int, first_sample: int, sample_time_s: float, mode: int,
               actuator_v, sensor_v) -> Answer:
        self.counts["blocks"] += 1
        u = np.asarray(actuator_v, dtype=float)
        y = np.asarray(sensor_v, dtype=float)
        gap = self.expected_sample is not None and first_sample != self.expected_sample
        if gap:
            self.counts["gaps"] += 1
            self.reset(f"gap in first_sample: expected {self.expected_sample}, got {first_sample}")
        elif self.mode is not None and mode != self.mode:
            self.reset(f"mode changed from {self.mode} to {mode}")
        self.expected_sample = first_sample + len(y)
        self.mode = mode
        self._ensure(sample_time_s)
        estimates = []
        if len(u) != len(y) or len(y) == 0:
            self.counts["bad_blocks"] += 1
            self.reset(f"block {block} has {len(u)} actuator and {len(y)} sensor samples")
            self._ensure(sample_time_s)
        else:
            restarts = self.estimator.restarts
            before = self._restart_counts
            estimates = self.estimator.update(u, y)
            if self.estimator.restarts != restarts:   # the per-cause counts only then
                after = self._restart_counts = self.estimator.restart_counts
                if any(after[k] > before[k] for k in after if k not in _ROUTINE_RESTARTS) \
                        and not self.pending_reason:
                    self.pending_reason = self.estimator.last_reset_reason
        accepted = estimates[-1] if estimates else None
        if accepted is not None and not all(math.isfinite(v) and v > 0 for v in (
                accepted.omega_n_rad_s, accepted.sigma, accepted.zeta)):
            self.counts["refused_nonfinite"] += 1
            self.pending_reason = f"estimate not finite and positive: {accepted}"
            accepted = None
        if accepted is not None:
            self.counts["converged"] += 1
            values = (accepted.omega_n_rad_s, accepted.sigma, accepted.zeta,
                      accepted.convergence_ratio, accepted.operation_time_s)
        else:
            running = self.estimator.running
            values = (running.omega_n_rad_s, running.sigma, running.zeta,
                      running.convergence_ratio, running.window_time_s)
        reason, self.pending_reason = self.pending_reason, ""
        return Answer(block, self.expected_sample * sample_time_s, accepted is not None, *values,
                      self.restarts_before + self.estimator.restarts, reason, gap, mode,
                      float(getattr(self.estimator, "forgetting_factor", 1.0)))
