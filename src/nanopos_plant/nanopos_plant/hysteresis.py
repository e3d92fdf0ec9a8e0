"""Piezo hysteresis as a Prandtl-Ishlinskii operator, and its exact inverse.

The operator (Krejci and Kuhnen's form) is a weighted sum of play operators on the drive
``u`` (DAC volts)::

    v_k = w_0 u_k + sum_i w_i p_i,k,    p_i,k = max(u_k - r_i, min(u_k + r_i, p_i,k-1))

with thresholds ``0 < r_1 < ... < r_n`` and weights ``w_0 > 0, w_i >= 0``. It is
rate-independent, and its inverse is a Prandtl-Ishlinskii operator too, with thresholds
``r'_j = sum_{i<=j} w_i (r_j - r_i)`` and weights ``w'_0 = 1 / w_0``,
``w'_j = -w_j / (W_j W_{j-1})`` (``W_j = w_0 + ... + w_j``), which is what the feed-forward
compensator runs. Parameters by physical meaning, the width of the loop and its shape, and
how a lab fits them: docs/stage_nonlinear.md.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from nanopos_common.checks import finite, positive
from nanopos_common.jit import jit

__all__ = ["Hysteresis", "PlayOperator", "play_operator_step", "run_play_operator"]


@dataclasses.dataclass(frozen=True)
class PlayOperator:
    """``w_0`` and the plays' thresholds ``r_i`` (volts) and weights ``w_i``."""

    linear_weight: float
    thresholds_v: np.ndarray
    weights: np.ndarray

    def inverse(self) -> "PlayOperator":
        """The exact inverse operator (eq. in the module docstring)."""
        r = np.concatenate([[0.0], self.thresholds_v])
        w = np.concatenate([[self.linear_weight], self.weights])
        cumulative = np.cumsum(w)
        r_inverse = np.array([np.sum(w[:j + 1] * (r[j] - r[:j + 1])) for j in range(len(r))])
        w_inverse = -w[1:] / (cumulative[1:] * cumulative[:-1])
        return PlayOperator(1.0 / w[0], r_inverse[1:], w_inverse)

    def slope_range(self) -> tuple[float, float]:
        """The operator's smallest and largest local slope: ``w_0`` right after a reversal
        (no play moves) and ``W_n = w_0 + ... + w_n`` once every play moves."""
        return float(self.linear_weight), float(self.linear_weight + np.sum(self.weights))

    def packed(self) -> np.ndarray:
        """``[w_0, r_1..r_n, w_1..w_n]`` for the compiled loop."""
        return np.concatenate([[self.linear_weight], self.thresholds_v, self.weights])


@jit
def play_operator_step(packed, plays, u):
    """``v`` for one sample of the operator ``packed`` (``PlayOperator.packed``); the plays'
    outputs ``plays`` are updated in place."""
    n = plays.shape[0]
    v = packed[0] * u
    for i in range(n):
        r = packed[1 + i]
        p = plays[i]
        if p < u - r:
            p = u - r
        elif p > u + r:
            p = u + r
        plays[i] = p
        v += packed[1 + n + i] * p
    return v


@jit
def _run(packed, plays, u, out):
    for k in range(u.shape[0]):
        out[k] = play_operator_step(packed, plays, u[k])


def run_play_operator(operator: PlayOperator, u: np.ndarray,
                      plays: np.ndarray | None = None) -> np.ndarray:
    """The operator's output for the drive ``u`` (from relaxed plays unless ``plays`` is given;
    it is updated in place)."""
    u = np.ascontiguousarray(u, dtype=float)
    plays = np.zeros(operator.thresholds_v.size) if plays is None else plays
    out = np.empty_like(u)
    _run(operator.packed(), plays, u, out)
    return out


@dataclasses.dataclass(frozen=True)
class Hysteresis:
    """A piezo's hysteresis set by what a lab measures.

    ``loop_width``: the widest vertical opening of the loop that a full-stroke triangle
    (``+-stroke_v``) draws, as a fraction of the output's peak-to-peak (open-loop stacks:
    0.10-0.15). ``shape`` >= 0: how the plays' weights fall with their threshold,
    ``exp(-shape r / stroke)``; 0 spreads them evenly (the loop's branches are parabolas),
    larger values round the loop's ends and steepen its middle. ``plays``: how many play
    operators make the loop (its branches are piecewise linear with that many pieces).
    The weights are scaled so that a full stroke gives a full stroke: the front end keeps the
    linear stage's gain at full stroke.
    """

    loop_width: float = 0.12
    stroke_v: float = 10.0
    shape: float = 1.0
    plays: int = 12

    def __post_init__(self):
        width = finite("hysteresis loop_width", self.loop_width)
        if not 0.0 <= width < 0.5:
            raise ValueError(f"hysteresis loop_width must be in [0, 0.5), got {width!r}")
        positive("hysteresis stroke_v", self.stroke_v)
        positive("hysteresis shape", self.shape, allow_zero=True)
        if isinstance(self.plays, bool) or not isinstance(self.plays, int) \
                or not 1 <= self.plays <= 64:
            raise ValueError(f"hysteresis plays must be an integer in 1..64, got {self.plays!r}")
        widest = self._widest()
        if width >= widest:
            raise ValueError(f"hysteresis loop_width must be below {widest:.3g} with shape "
                             f"{self.shape:g} and {self.plays} plays (wider needs a negative "
                             f"linear weight), got {width!r}")

    def _sums(self):
        """The thresholds, the shape's weights, and ``S1``, ``S0`` of the width formula: at
        ``u = 0`` a play of threshold ``r`` opens the loop by ``2 min(r, stroke - r)`` (one that
        has not moved since the last reversal sits at ``-+(stroke - r)``); at ``u = stroke``
        it is at ``stroke - r``. At ``w_0 = 1`` and ``w_i = c shape_i`` the width over the
        peak-to-peak is ``c S1 / (stroke + c S0)``."""
        stroke = float(self.stroke_v)
        thresholds = stroke * (np.arange(1, self.plays + 1) - 0.5) / self.plays
        shape_weights = np.exp(-self.shape * thresholds / stroke)
        opening = float(np.sum(shape_weights * np.minimum(thresholds, stroke - thresholds)))
        above = float(np.sum(shape_weights * (stroke - thresholds)))
        return thresholds, shape_weights, opening, above

    def _widest(self) -> float:
        """The width ``c S1 / (stroke + c S0)`` tends to as ``c`` grows: ``S1 / S0``."""
        _, _, opening, above = self._sums()
        return opening / above

    def sigma_tolerance(self) -> float:
        """How far below the linear stage's ``sigma`` a linear estimate may read, relative to
        the estimate: ``1 / sqrt(w_0) - 1``.

        A linear estimator reads ``sigma`` as ``sqrt(g)`` times the linear stage's, ``g`` the
        front end's gain for its drive: ``w_0`` (``PlayOperator.slope_range``) for a drive
        under the smallest play's threshold, up to 1 for a full stroke (the weights keep the
        linear stage's gain at full stroke). So the linear stage's ``sigma`` is at most
        ``1 / sqrt(w_0)`` times any estimate (docs/stage_nonlinear.md: 0.18 for the presets'
        12 % loop)."""
        low, _ = self.operator().slope_range()
        return float(1.0 / np.sqrt(low) - 1.0)

    def operator(self) -> PlayOperator:
        stroke = float(self.stroke_v)
        thresholds, shape_weights, opening, above = self._sums()
        scale = self.loop_width * stroke / (opening - self.loop_width * above)
        gain = stroke / (stroke + scale * above)
        return PlayOperator(gain, thresholds, gain * scale * shape_weights)
