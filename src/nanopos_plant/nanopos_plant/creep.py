"""Piezo creep as a linear creep operator: a bank of slow first-order modes.

The drive ``v`` (the hysteresis operator's output) reaches the stage as
``v + sum_j c_j z_j`` with ``tau_j dz_j/dt = v - z_j``: one mode per decade of time from
``first_time_constant_s`` on, each of weight ``c_j = per_decade``, so that after a step the
displacement grows by ``per_decade`` of the step per decade of time (log law) between the first
and the last time constant, and settles after that. Discretised exactly for a held ``v``::

    z_j,k+1 = a_j z_j,k + (1 - a_j) v_k,    a_j = exp(-T / tau_j)

Readings and how a lab fits the parameters: docs/stage_nonlinear.md.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from nanopos_common.checks import finite, positive
from nanopos_common.jit import jit

__all__ = ["Creep", "creep_step", "run_creep"]


@dataclasses.dataclass(frozen=True)
class Creep:
    """``per_decade``: growth after a step per decade of time, as a fraction of the step
    (typical stacks: 0.01-0.05); ``first_time_constant_s`` and ``decades``: where the log law
    holds (from the first time constant over that many decades)."""

    per_decade: float = 0.02
    first_time_constant_s: float = 0.1
    decades: int = 4

    def __post_init__(self):
        rate = finite("creep per_decade", self.per_decade)
        if not 0.0 <= rate <= 0.2:
            raise ValueError(f"creep per_decade must be in [0, 0.2], got {rate!r}")
        positive("creep first_time_constant_s", self.first_time_constant_s)
        if isinstance(self.decades, bool) or not isinstance(self.decades, int) \
                or not 1 <= self.decades <= 8:
            raise ValueError(f"creep decades must be an integer in 1..8, got {self.decades!r}")

    @property
    def time_constants_s(self) -> np.ndarray:
        return self.first_time_constant_s * 10.0 ** np.arange(self.decades)

    def packed(self, sample_time_s: float) -> np.ndarray:
        """``[a_1..a_m, c_1..c_m]`` at ``sample_time_s`` for the compiled loop."""
        positive("sample_time_s", sample_time_s)
        poles = np.exp(-sample_time_s / self.time_constants_s)
        return np.concatenate([poles, np.full(self.decades, float(self.per_decade))])

    def step_response(self, time_s) -> np.ndarray:
        """The continuous step response ``1 + sum_j c_j (1 - exp(-t / tau_j))``."""
        t = np.asarray(time_s, dtype=float)[..., None]
        return 1.0 + self.per_decade * np.sum(1.0 - np.exp(-t / self.time_constants_s), axis=-1)

    @property
    def static_gain(self) -> float:
        """What a held step reaches at last: ``1 + decades * per_decade``."""
        return 1.0 + self.decades * self.per_decade


@jit
def creep_step(packed, modes, v):
    """The stage's drive for one sample; the creep modes ``modes`` advance in place."""
    m = modes.shape[0]
    out = v
    for j in range(m):
        out += packed[m + j] * modes[j]
        modes[j] = packed[j] * modes[j] + (1.0 - packed[j]) * v
    return out


@jit
def _run(packed, modes, v, out):
    for k in range(v.shape[0]):
        out[k] = creep_step(packed, modes, v[k])


def run_creep(creep: Creep, v: np.ndarray, sample_time_s: float) -> np.ndarray:
    """The creep operator's output for the drive ``v``, from rest."""
    v = np.ascontiguousarray(v, dtype=float)
    out = np.empty_like(v)
    _run(creep.packed(sample_time_s), np.zeros(creep.decades), v, out)
    return out
