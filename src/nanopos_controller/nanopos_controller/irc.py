"""Integral Resonant Control with integral tracking (seed 000, Sec. IV-B, Fig. 7, eq. 16).

Loop and signs (the reading settled here)
-----------------------------------------
With the one-mode stage ``G = sigma**2 / (s**2 + 2 zeta omega_n s + omega_n**2)`` (eq. 1) the
controller is::

    u = (K_d / s) (y + d u + w),        w = (K_t / s) (r - y)

that is, negative feedback through ``C_d = -K_d / s`` around the stage with the feed-through
``d`` added (``G + d``), and the tracking integral ``C_t = -K_t / s`` of ``y - r`` feeding the
damping loop. With the gains of eq. 16 (``K_d > 0``, ``d < -sigma**2 / omega_n**2``, ``K_t > 0``
for a lightly damped mode) the closed-loop characteristic polynomial is::

    s**4 + (2 zeta omega_n - K_d d) s**3 + (omega_n**2 - 2 zeta omega_n K_d d) s**2
         - K_d (d omega_n**2 + sigma**2) s + K_d K_t sigma**2

and matching it to the 4th-order Butterworth polynomial
``s**4 + alpha omega_d s**3 + beta omega_d**2 s**2 + alpha omega_d**3 s + omega_d**4`` gives
exactly eq. 16. The reference-to-output transfer function is then the Butterworth low-pass
``omega_d**4 / B(s)`` itself (unit DC gain, -3 dB at ``omega_d``). The "textbook" sign
``C = +K/s`` with these gains is unstable.

Discretisation (the kernel the rig runs once per sample)
--------------------------------------------------------
The rig reads ``y_k``, computes ``u_k`` and holds it for one sample, so the sampled stage lags
the continuous one by half a sample, ``P(z) ~ G(s) exp(-s T / 2)``. Eq. 16 is very sensitive to
that lag: closed with a plain backward-Euler or trapezoidal (Tustin) emulation at 30 kHz, the
loop's poles land 20-40 % away from the Butterworth pattern and the bandwidth drops by 10 %.
The kernel therefore gives every path of the loop the continuous phase to first order in
``omega T``, using that a backward-Euler integrator ``T z / (z - 1)`` leads ``1/s`` by half a
sample and a trapezoidal one matches it::

    w_k = w_{k-1} + T K_t (e_k + e_{k-1}) / 2                 e_k = r_k - y_k
    u_k = u_{k-1} + T K_d (y_k + w_k + d (u_k + u_{k-1}) / 2)

- the measured ``y`` enters the damping integrator by backward Euler: its half-sample lead
  cancels the hold's lag, as ``y`` has passed through the hold;
- the feed-through ``d u`` and the tracking integral do not pass through the hold before they
  reach the damping integrator, so they are integrated trapezoidally (the tracking path
  then crosses the damping integrator's lead and the hold's lag, which cancel).

The feed-through makes the second line an algebraic loop in ``u_k``; it is linear, so the
kernel solves it exactly, ``u_k = ((1 + h) u_{k-1} + T K_d (y_k + w_k)) / (1 - h)`` with
``h = T K_d d / 2``, and keeps the previous output ``u_{k-1}`` (and ``e_{k-1}``) in its state.
For the X axis of Table I at 30 kHz the discrete closed-loop poles lie within 1 % of
``omega_d`` of the Butterworth pattern and the bandwidth is 393 Hz against 394 Hz designed.
The stability check (``stability.py``) closes this exact per-sample arithmetic around the
discretised stage.

Anti-windup
-----------
The tuning carries the output range ``[u_min_v, u_max_v]`` (set it to the rig's DAC range and
amplifier input limit). The kernel clips ``u_k`` to it and stores the clipped value, so the
damping integrator is clamped and its feed-through term sees the voltage actually applied. The
tracking integrator integrates conditionally: a sample whose increment of ``w`` would push an
already saturated output further out leaves ``w`` unchanged.

Bumpless retuning
-----------------
At a tuning swap the output ``u_{k-1}`` and the error ``e_{k-1}`` carry over and ``w`` is
shifted by ``(d_old - d_new) u_{k-1}``, so that the damping integrator's input
``y + w + d u`` is the same under both tunings. ``u`` does not jump: its first change under the
new tuning is the old one scaled by about ``K_d_new / K_d_old`` (none at equilibrium, where
that input is 0). Keeping ``w`` unshifted would add ``T K_d_new (d_new - d_old) u`` at once.
"""
from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

from nanopos_common.jit import jit

__all__ = ["ALPHA", "BETA", "IrcTuning", "tune_irc", "PARAM_NAMES", "STATE_SIZE",
           "default_params", "step", "bumpless", "linear_model"]

ALPHA = math.sqrt(2.0**1.5 + 4.0)
"""``alpha`` of eq. 16 (the s**3 and s coefficient of the 4th-order Butterworth polynomial)."""
BETA = math.sqrt(2.0) + 2.0
"""``beta`` of eq. 16 (the s**2 coefficient of the 4th-order Butterworth polynomial)."""

PARAM_NAMES = ("k_d", "d", "k_t", "sample_time_s", "u_min_v", "u_max_v")
"""``k_d`` and ``k_t`` in rad/s, ``d`` in V/V, the sample time the kernel integrates with and
the output range it clips to."""
STATE_SIZE = 3
"""State ``[u_{k-1}, w_{k-1}, e_{k-1}]``: the last (clipped) output, the tracking integral and
the last tracking error."""

_DEFAULT_SAMPLE_TIME_S = 1.0 / 30e3  # the rig's 30 kHz of seed 000, Sec. II
_DEFAULT_RANGE_V = 10.0  # +-10 V, the DAC range of the rig's default converters


def _positive(name: str, value) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value) \
            or value <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


@dataclasses.dataclass(frozen=True)
class IrcTuning:
    """The gains of eq. 16 and the Butterworth radius they place the poles on."""

    k_d: float
    d: float
    k_t: float
    omega_d_rad_s: float

    def params(self, sample_time_s: float, u_min_v: float = -_DEFAULT_RANGE_V,
               u_max_v: float = _DEFAULT_RANGE_V) -> np.ndarray:
        """The kernel's parameter vector (``PARAM_NAMES`` order) for a sample time and range."""
        _positive("sample_time_s", sample_time_s)
        if not (math.isfinite(u_min_v) and math.isfinite(u_max_v) and u_min_v < u_max_v):
            raise ValueError(f"output range must be finite with u_min_v < u_max_v, "
                             f"got [{u_min_v!r}, {u_max_v!r}]")
        return np.array([self.k_d, self.d, self.k_t, float(sample_time_s), float(u_min_v),
                         float(u_max_v)])


def tune_irc(omega_n_rad_s: float, zeta: float, sigma: float) -> IrcTuning:
    """IRC gains from the one-mode parameters (seed 000, eq. 16).

    Parameters
    ----------
    omega_n_rad_s, zeta, sigma
        The dominant mode of eq. 1 (an estimate, eq. 15, or Table I).

    Returns
    -------
    IrcTuning
        ``k_d``, ``d``, ``k_t`` and ``omega_d_rad_s`` of eq. 16.

    Raises
    ------
    ValueError
        If an argument is not a finite positive number, or ``zeta`` is too large for eq. 16 to
        give an IRC (``K_d > 0``, ``d < 0``), which happens from ``zeta`` of about 0.422 on.
    """
    w = _positive("omega_n_rad_s", omega_n_rad_s)
    z = _positive("zeta", zeta)
    s2 = _positive("sigma", sigma) ** 2
    radicand = (ALPHA**2 - 4.0 * BETA) * z * z + BETA
    if radicand < 0.0:
        raise ValueError(f"zeta must be below 1/sqrt(2) for eq. 16, got {zeta!r}")
    w_d = (w * ALPHA * z + w * math.sqrt(radicand)) / BETA
    k_d_numerator = -2.0 * ALPHA * z * w_d**3 + w * BETA * w_d**2 - w**3
    if not k_d_numerator > 0.0:
        raise ValueError(f"zeta={zeta!r} is too large: eq. 16 gives K_d <= 0 (no IRC) "
                         f"from zeta of about 0.42 on")
    k_d = k_d_numerator / (2.0 * z * s2)
    d = (BETA * s2 * w_d**2 - w**2 * s2) / (2.0 * w * ALPHA * z * w_d**3
                                             - w**2 * BETA * w_d**2 + w**4)
    k_t = 2.0 * z * w_d**4 / (w * BETA * w_d**2 - 2.0 * ALPHA * z * w_d**3 - w**3)
    return IrcTuning(k_d, d, k_t, w_d)


def default_params() -> np.ndarray:
    """The law switched off: all gains 0, so ``u`` holds 0."""
    return np.array([0.0, 0.0, 0.0, _DEFAULT_SAMPLE_TIME_S, -_DEFAULT_RANGE_V,
                     _DEFAULT_RANGE_V])


@jit
def step(params, state, r, y):
    """One sample of the delay-aligned IRC with conditional tracking integration."""
    k_d, d, k_t, t_s, u_lo, u_hi = params[0], params[1], params[2], params[3], params[4], params[5]
    u_prev, w_prev, e_prev = state[0], state[1], state[2]
    half = 0.5 * t_s * k_d * d
    inertia = (1.0 + half) / (1.0 - half)
    gain = t_s * k_d / (1.0 - half)
    e = r - y
    w = w_prev + 0.5 * t_s * k_t * (e + e_prev)
    u = inertia * u_prev + gain * (y + w)
    push = gain * (w - w_prev)
    if (u > u_hi and push > 0.0) or (u < u_lo and push < 0.0):
        w = w_prev
        u = inertia * u_prev + gain * (y + w)
    if u > u_hi:
        u = u_hi
    elif u < u_lo:
        u = u_lo
    state[0] = u
    state[1] = w
    state[2] = e
    return u


def bumpless(old_params: np.ndarray, new_params: np.ndarray, state: np.ndarray) -> np.ndarray:
    """State for ``new_params`` that keeps ``u`` and the damping integrator's input continuous."""
    u_prev, w_prev, e_prev = state
    return np.array([u_prev, w_prev + (old_params[1] - new_params[1]) * u_prev, e_prev])


def linear_model(params: np.ndarray, sample_time_s: float):
    """The kernel's per-sample arithmetic, unsaturated, as a discrete state space.

    State ``x_k = [u_{k-1}, w_{k-1}, e_{k-1}]``, inputs ``[r_k, y_k]``::

        x_{k+1} = A x_k + B [r_k, y_k],   u_k = C x_k + D [r_k, y_k]

    Parameters
    ----------
    params
        The kernel's parameter vector (``PARAM_NAMES``).
    sample_time_s
        The rig's sample time; it must be the one the tuning was discretised for.

    Returns
    -------
    tuple of numpy.ndarray
        ``(A (3, 3), B (3, 2), C (3,), D (2,))``.

    Raises
    ------
    ValueError
        If the tuning's sample time differs from ``sample_time_s``, its output range is empty,
        or the feed-through loop ``1 - T K_d d / 2`` is not positive.
    """
    k_d, d, k_t, t_s, u_lo, u_hi = (float(p) for p in params)
    if not math.isclose(t_s, sample_time_s, rel_tol=1e-9):
        raise ValueError(f"tuning was discretised for sample_time_s={t_s!r}, "
                         f"the rig runs at {sample_time_s!r}")
    if not u_lo < u_hi:
        raise ValueError(f"output range needs u_min_v < u_max_v, got [{u_lo!r}, {u_hi!r}]")
    half = 0.5 * t_s * k_d * d
    if not 1.0 - half > 0.0:
        raise ValueError(f"feed-through loop 1 - T k_d d / 2 = {1.0 - half!r} must be > 0")
    inertia = (1.0 + half) / (1.0 - half)
    gain = t_s * k_d / (1.0 - half)
    tracking = 0.5 * t_s * k_t
    w_from_x = np.array([0.0, 1.0, tracking])
    w_from_in = np.array([tracking, -tracking])
    c = np.array([inertia, 0.0, 0.0]) + gain * w_from_x
    dd = np.array([0.0, gain]) + gain * w_from_in
    a = np.vstack([c, w_from_x, np.zeros(3)])
    b = np.vstack([dd, w_from_in, [1.0, -1.0]])
    return a, b, c, dd
