"""POEDM: switching between closed-loop control and open-loop identification (seed 001,
Sec. 4, Algorithm 1, eq. 11).

The supervisor watches two observers and keeps each mode for a minimum time:

- closed loop -> identification when ``L_c > L_c0`` after at least ``t_c0``;
- identification -> closed loop when the identification is complete (``L_o > L_o0``) after at
  least ``t_o0``.

Readings settled here (the paper's text and Algorithm 1 differ, and as printed neither
observer can work):

- Eq. 11 gives ``L_c = a r_1`` for a stationary reference, compared with ``L_c0``: that is a
  function of the reference only and cannot see the plant change. Read with its own words
  ("a is the error range index", 1.05 to 1.10; "in terms of accurate tracking"), the band is
  ``|y| <= a |r_1|``, i.e. ``|e| <= (a - 1) |r_1|``. The observer here is the ratio of
  exponentially weighted moving averages of ``|e|`` and ``|r_1|`` over the last blocks,
  ``L_c = EWMA|e| / EWMA|r_1|``, against ``L_c0 = a - 1``: a loop that starts to ring after a
  resonance shift leaves the band within a few periods, a well-tuned loop stays inside.
  The non-stationary form ``log10 |e|`` is the ``log_error`` observer, with ``L_c0`` a level
  of ``log10`` volts.
- Neither form suits a PI loop tracking a triangle: its steady ramp lag alone is several per
  cent of ``|r_1|`` and moves with the reference frequency. The ``error_growth`` observer
  (this project's; the default) divides ``EWMA|e|`` by the smallest value it has taken since
  the loop closed (the loop's own tracking level; counted once the average has run for
  ``2 / observer_weight`` blocks, so that the start-up transient is not taken for it) and
  leaves closed loop when that ratio exceeds ``error_growth_limit``: a notch left on a
  resonance that has moved lets the loop ring, and the ratio grows by orders of magnitude,
  while the lag keeps it near 1. ``observer_weight`` is per block, so the memory it gives is
  a number of blocks (:func:`observer_weight_for` converts a memory in seconds).
- ``L_o`` is the VFF-RLS forgetting factor ``lambda(k)`` against ``L_o0 = (1 + lambda_min)/2``
  (Algorithm 1; the prose's ``(1 - lambda_min)/2`` cannot be reached by a forgetting factor).
  ``lambda_min`` is one design variable of Algorithm 1, shared by the tracker (eq. 10 keeps
  ``lambda(k)`` in ``(lambda_min, 1)``) and this test: :func:`check_identification_threshold`
  refuses a supervisor whose ``lambda_min`` differs from its tracker's. With a lower one,
  ``L_o0`` falls to or below the tracker's floor and every ``lambda(k)`` passes (0.98 against
  the tracker's 0.99 gave ``L_o0`` = 0.99: identification ended at ``t_o0`` whatever the fit
  did). The default is the tracker's default, 0.99.
  For estimators without a forgetting factor (the algebraic one) the identification is
  complete when ``min_estimates`` consecutive converged estimates agree within
  ``estimate_tolerance`` of their median; ``L_o`` is then the number of agreeing estimates.
- Entering identification, the reference keeps running and Gaussian noise ``r_2`` of
  ``identification_std_v`` is added (the rig runs ``u = r_1 + r_2``); the estimator
  re-initiates on the mode change. On the switch back the ANF centre is the controller's
  latest accepted tuning, made from the identification's estimates.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from nanopos_common.jit import jit
from nanopos_common.modes import CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION

__all__ = ["PoedmSettings", "Poedm", "ModeDecision", "CLOSED_LOOP", "OPEN_LOOP_IDENTIFICATION",
           "VFF_LAMBDA_MIN", "identification_threshold", "check_identification_threshold",
           "observer_weight_for", "block_observations", "warm_up"]

# lambda_min of eq. 10 in nanopos_estimator.rls.VffRlsTracker (its min_forgetting_factor
# default); tests/controller/test_poedm.py checks that the two stay equal.
VFF_LAMBDA_MIN = 0.99


def identification_threshold(lambda_min: float) -> float:
    """``L_o0 = (1 + lambda_min) / 2`` (Algorithm 1; Sec. 4 item 2): the midpoint ``f_0`` of
    eq. 10, so that ``lambda(k)`` passes it exactly when ``g E_m(k) < 0`` (eq. 9: the
    a-priori error below its running mean)."""
    return 0.5 * (1.0 + lambda_min)


def check_identification_threshold(lambda_min: float, estimator_lambda_min: float) -> float:
    """``L_o0`` for a supervisor with ``lambda_min`` that watches a VFF-RLS tracker with
    ``estimator_lambda_min``; a ``ValueError`` with a one-line reason if the pair differs.

    Algorithm 1 has one design variable ``lambda_min``: eq. 10 keeps the tracker's
    ``lambda(k)`` in ``(lambda_min, 1)`` and the supervisor compares it with
    ``(1 + lambda_min) / 2``. A smaller ``lambda_min`` in the supervisor puts ``L_o0`` below
    the tracker's ``f_0``, and at or below its floor (every ``lambda(k)`` passes) once
    ``lambda_min <= 2 estimator_lambda_min - 1``; a larger one is not the paper's test either.
    Both are refused rather than read one way.

    Returns
    -------
    float
        ``L_o0`` of the pair.

    Raises
    ------
    ValueError
        ``supervisor parameter lambda_min: must equal the estimator's min_forgetting_factor
        ...``, one line.
    """
    threshold = identification_threshold(lambda_min)
    if not math.isclose(lambda_min, estimator_lambda_min, rel_tol=0.0, abs_tol=1e-12):
        floor = ("at or below the tracker's floor, so every lambda(k) passes"
                 if threshold <= estimator_lambda_min else
                 f"not Algorithm 1's {identification_threshold(estimator_lambda_min):.6g}")
        raise ValueError(f"supervisor parameter lambda_min: must equal the estimator's "
                         f"min_forgetting_factor {estimator_lambda_min:.6g} (L_o0 = "
                         f"{threshold:.6g} is {floor}), got {lambda_min!r}")
    return threshold


def observer_weight_for(block_duration_s: float, memory_s: float) -> float:
    """The per-block EWMA weight ``observer_weight`` that gives ``L_c`` a memory of
    ``memory_s`` with blocks of ``block_duration_s``: ``1 - exp(-block / memory)``. The
    weight is per block, so the same weight is a ten times longer memory with ten times
    longer blocks (poedm.yaml's 0.05 per 1 ms block is a 19.5 ms memory)."""
    if not (block_duration_s > 0.0 and memory_s > 0.0):
        raise ValueError(f"block_duration_s and memory_s must be > 0, got "
                         f"{block_duration_s!r} and {memory_s!r}")
    return 1.0 - math.exp(-block_duration_s / memory_s)


@jit
def _pairwise_sum(values):
    """The sum of a float64 array as numpy's ``add.reduce`` computes it, bit for bit: below 8
    items in turn; up to 128 in eight running sums over strides of 8, joined in pairs, then
    the rest in turn; above that, the two halves (the first a multiple of 8 long) summed so."""
    n = values.size
    if n < 8:
        total = 0.0
        for i in range(n):
            total += values[i]
        return total
    if n <= 128:
        sums = values[:8].copy()
        i = 8
        while i < n - n % 8:
            for j in range(8):
                sums[j] += values[i + j]
            i += 8
        total = ((sums[0] + sums[1]) + (sums[2] + sums[3])) + ((sums[4] + sums[5])
                                                               + (sums[6] + sums[7]))
        while i < n:
            total += values[i]
            i += 1
        return total
    half = n // 2
    half -= half % 8
    return _pairwise_sum(values[:half]) + _pairwise_sum(values[half:])


@jit
def block_observations(reference, sensor_v):
    """``(mean |e|, mean |r|, rms e)`` of a block, ``e = y - r``, equal bit for bit to numpy's
    ``mean`` of the same arrays (NaN for an empty block); compiled, since the supervisor reads
    every block (the numpy expressions took about 17 us a block, this 0.7 us)."""
    n = reference.size
    if n == 0:
        return math.nan, math.nan, math.nan
    error = sensor_v - reference
    return (_pairwise_sum(np.abs(error)) / n, _pairwise_sum(np.abs(reference)) / n,
            math.sqrt(_pairwise_sum(error * error) / n))


def warm_up() -> None:
    """Compile (or load from numba's cache) the block observations before the first block."""
    block_observations(np.zeros(1), np.zeros(1))


@dataclasses.dataclass(frozen=True)
class PoedmSettings:
    closed_loop_observer: str = "error_growth"  # error_growth | error_band | log_error
    error_range_index: float = 1.05             # a of eq. 11
    log_error_threshold: float = -2.0           # L_c0 of the log_error observer, log10 V
    error_growth_limit: float = 3.0             # L_c0 of the error_growth observer
    observer_weight: float = 0.05               # EWMA weight per block of the error band
    min_closed_loop_s: float = 0.5              # t_c0
    min_identification_s: float = 1.0           # t_o0
    identification_std_v: float = 1.0           # std of r2
    lambda_min: float = VFF_LAMBDA_MIN          # the tracker's: L_o0 = (1 + lambda_min)/2
    min_estimates: int = 3
    estimate_tolerance: float = 0.02
    identify_at_s: tuple[float, ...] = ()      # identifications asked for, simulated s

    def __post_init__(self):
        if self.closed_loop_observer not in ("error_growth", "error_band", "log_error"):
            raise ValueError(f"supervisor parameter closed_loop_observer: must be error_growth, "
                             f"error_band or log_error, got {self.closed_loop_observer!r}")
        checks = {"error_range_index": self.error_range_index > 1.0,
                  "observer_weight": 0.0 < self.observer_weight <= 1.0,
                  "min_closed_loop_s": self.min_closed_loop_s >= 0.0,
                  "min_identification_s": self.min_identification_s >= 0.0,
                  "identification_std_v": self.identification_std_v >= 0.0,
                  "lambda_min": 0.0 < self.lambda_min < 1.0,
                  "estimate_tolerance": self.estimate_tolerance > 0.0,
                  "error_growth_limit": self.error_growth_limit > 1.0,
                  "log_error_threshold": math.isfinite(self.log_error_threshold)}
        for name, ok in checks.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not math.isfinite(value) or not ok:
                raise ValueError(f"supervisor parameter {name}: out of range, got {value!r}")
        if isinstance(self.min_estimates, bool) or not isinstance(self.min_estimates, int) \
                or self.min_estimates < 1:
            raise ValueError(f"supervisor parameter min_estimates: must be an integer >= 1, "
                             f"got {self.min_estimates!r}")
        for time_s in self.identify_at_s:
            if isinstance(time_s, bool) or not isinstance(time_s, (int, float)) or \
                    not math.isfinite(time_s) or time_s < 0.0:
                raise ValueError(f"supervisor parameter identify_at_s: times must be finite "
                                 f"and >= 0 s, got {time_s!r}")


@dataclasses.dataclass(frozen=True)
class ModeDecision:
    mode: int
    closed_loop_observer: float
    open_loop_observer: float
    identification_std_v: float
    reason: str


class Poedm:
    """Algorithm 1's mode logic, fed one block and (optionally) one estimate at a time.

    ``estimator_lambda_min``: the ``lambda_min`` of the VFF-RLS tracker whose forgetting
    factor will be observed, if any; a pair that differs is refused
    (:func:`check_identification_threshold`).
    """

    def __init__(self, settings: PoedmSettings = PoedmSettings(),
                 estimator_lambda_min: float | None = None):
        if estimator_lambda_min is not None:
            check_identification_threshold(settings.lambda_min, estimator_lambda_min)
        self.settings = settings
        self.mode = CLOSED_LOOP
        self.mode_since_s = 0.0
        self._error = 0.0
        self._reference = 0.0
        self._log_error = -math.inf
        self._lowest_error = math.inf
        self._blocks_observed = 0
        self._observed = False
        self._forgetting_factor = math.nan
        self._agreeing: list[float] = []
        self._scheduled = sorted(float(t) for t in settings.identify_at_s)
        self._requested = False

    def request_identification(self) -> bool:
        """Leave closed loop for an identification at the next decision, whatever ``L_c``
        shows and however long the loop has been closed (a lab's request after a change it
        knows of: a payload, a new sample). False if an identification is running already."""
        if self.mode != CLOSED_LOOP:
            return False
        self._requested = True
        return True

    @property
    def closed_loop_observer(self) -> float:
        s = self.settings
        if s.closed_loop_observer == "log_error":
            return self._log_error
        if s.closed_loop_observer == "error_growth":
            return self._error / self._lowest_error if self._lowest_error > 0 else 0.0
        return self._error / self._reference if self._reference > 0 else 0.0

    @property
    def closed_loop_threshold(self) -> float:
        s = self.settings
        if s.closed_loop_observer == "log_error":
            return s.log_error_threshold
        if s.closed_loop_observer == "error_growth":
            return s.error_growth_limit
        return s.error_range_index - 1.0

    @property
    def open_loop_observer(self) -> float:
        if math.isfinite(self._forgetting_factor):
            return self._forgetting_factor
        return float(len(self._agreeing))

    def observe_block(self, reference, sensor_v) -> None:
        """Update ``L_c`` from a closed-loop block (identification blocks are not watched)."""
        if self.mode != CLOSED_LOOP:
            return
        error, ref, rms = block_observations(np.ascontiguousarray(reference, float),
                                             np.ascontiguousarray(sensor_v, float))
        w = self.settings.observer_weight
        if not self._observed:
            self._error, self._reference, self._observed = error, ref, True
        else:
            self._error += w * (error - self._error)
            self._reference += w * (ref - self._reference)
        self._blocks_observed += 1
        if self._blocks_observed >= 2.0 / w:   # the EWMA has forgotten how the loop started
            self._lowest_error = min(self._lowest_error, self._error)
        self._log_error = math.log10(rms) if rms > 0 else -math.inf

    def observe_estimate(self, converged: bool, omega_n_rad_s: float,
                         forgetting_factor: float = 1.0, has_forgetting: bool = False) -> None:
        """Update ``L_o`` from an estimator answer given in identification."""
        if self.mode != OPEN_LOOP_IDENTIFICATION:
            return
        if has_forgetting:
            self._forgetting_factor = forgetting_factor
            return
        if not converged or not math.isfinite(omega_n_rad_s):
            return
        self._agreeing.append(omega_n_rad_s)
        median = float(np.median(self._agreeing))
        tolerance = self.settings.estimate_tolerance
        if any(abs(w / median - 1.0) > tolerance for w in self._agreeing):
            self._agreeing = [omega_n_rad_s]

    def decide(self, time_s: float) -> ModeDecision:
        """The mode for the next block, at simulation time ``time_s`` (end of this block)."""
        s = self.settings
        in_mode_s = time_s - self.mode_since_s
        reason = ""
        due = [t for t in self._scheduled if t <= time_s + 1e-9]   # block times carry rounding
        self._scheduled = self._scheduled[len(due):]
        if self.mode == CLOSED_LOOP:
            l_c = self.closed_loop_observer
            if self._requested or due:
                asked = "requested" if self._requested else f"scheduled at {due[-1]:g} s"
                reason = f"identification {asked} (L_c {l_c:.4g}): identifying"
                self._requested = False
                self._switch(OPEN_LOOP_IDENTIFICATION, time_s)
            elif in_mode_s >= s.min_closed_loop_s and l_c > self.closed_loop_threshold:
                reason = (f"L_c {l_c:.4g} > L_c0 {self.closed_loop_threshold:.4g} after "
                          f"{in_mode_s:.3f} s in closed loop: identifying")
                self._switch(OPEN_LOOP_IDENTIFICATION, time_s)
        else:
            done, l_o = self._identified()
            if in_mode_s >= s.min_identification_s and done:
                reason = (f"identification complete (L_o {l_o:.4g}) after {in_mode_s:.3f} s: "
                          "closing the loop")
                self._switch(CLOSED_LOOP, time_s)
        std = s.identification_std_v if self.mode == OPEN_LOOP_IDENTIFICATION else 0.0
        return ModeDecision(self.mode, self.closed_loop_observer, self.open_loop_observer, std,
                            reason)

    def _identified(self) -> tuple[bool, float]:
        l_o = self.open_loop_observer
        if math.isfinite(self._forgetting_factor):
            return l_o > identification_threshold(self.settings.lambda_min), l_o
        return len(self._agreeing) >= self.settings.min_estimates, l_o

    def _switch(self, mode: int, time_s: float) -> None:
        self.mode, self.mode_since_s = mode, time_s
        self._forgetting_factor = math.nan
        self._agreeing = []
        self._observed = False
        self._lowest_error = math.inf
        self._blocks_observed = 0
