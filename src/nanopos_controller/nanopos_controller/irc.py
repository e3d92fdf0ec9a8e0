"""Integral Resonant Control with integral tracking (seed 000, Sec. IV-B, Fig. 7, eq. 16).

Around the one-mode stage ``G = sigma**2 / (s**2 + 2 zeta omega_n s + omega_n**2)`` (eq. 1)
the controller is::

    u = (K_d / s) (y + d u + w),        w = (K_t / s) (r - y)

(negative feedback through ``C_d = -K_d / s`` around ``G + d``); the gains of eq. 16 place the
closed loop's poles on the 4th-order Butterworth pattern of radius ``omega_d``, so that ``y/r``
is the Butterworth low-pass ``omega_d**4 / B(s)``. The kernel the rig runs once per sample is
the delay-aligned emulation (the measured ``y`` by backward Euler, whose half-sample lead
cancels the hold's lag; the feed-through and the tracking integral trapezoidally)::

    w_k = w_{k-1} + T K_t (e_k + e_{k-1}) / 2                 e_k = r_k - y_k
    u_k = u_{k-1} + T K_d (y_k + w_k + d (u_k + u_{k-1}) / 2)

with the algebraic loop in ``u_k`` solved exactly, ``u_k = ((1 + h) u_{k-1} + T K_d (y_k +
w_k)) / (1 - h)``, ``h = T K_d d / 2``. ``u_k`` is clipped to the tuning's output range and
stored clipped; the tracking integral integrates conditionally (anti-windup). At a retune ``w``
is shifted by ``(d_old - d_new) u_{k-1}`` so that the damping integrator's input ``y + w + d u``
is unchanged (bumpless). ``docs/irc.md`` has the readings: the loop signs, why this
discretisation, the anti-windup and bumpless measurements, the stability check.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from nanopos_common.checks import positive
from nanopos_common.jit import jit
from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ

from .contract import ControlLaw
from .pi_common import DEFAULT_RANGE_V, check_model_tuning, clip, output_range, pushes_out

if TYPE_CHECKING:
    from .rig_context import RigContext

__all__ = ["LAW", "ALPHA", "BETA", "IrcTuning", "tune_irc", "tuning_rule", "PARAM_NAMES",
           "PARAM_UNITS", "STATE_SIZE", "default_params", "step", "bumpless", "linear_model"]

ALPHA = math.sqrt(2.0**1.5 + 4.0)
"""``alpha`` of eq. 16 (the s**3 and s coefficient of the 4th-order Butterworth polynomial)."""
BETA = math.sqrt(2.0) + 2.0
"""``beta`` of eq. 16 (the s**2 coefficient of the 4th-order Butterworth polynomial)."""

PARAM_NAMES = ("k_d", "d", "k_t", "sample_time_s", "u_min_v", "u_max_v")
"""The gains of eq. 16, the sample time the kernel integrates with and the output range it
clips to."""
PARAM_UNITS = ("1/s", "V/V", "1/s", "s", "V", "V")
STATE_SIZE = 3
"""State ``[u_{k-1}, w_{k-1}, e_{k-1}]``: the last (clipped) output, the tracking integral and
the last tracking error."""

_DEFAULT_SAMPLE_TIME_S = 1.0 / DEFAULT_SAMPLE_RATE_HZ  # the rig's 30 kHz of seed 000, Sec. II


@dataclasses.dataclass(frozen=True)
class IrcTuning:
    """The gains of eq. 16 and the Butterworth radius they place the poles on."""

    k_d: float
    d: float
    k_t: float
    omega_d_rad_s: float

    def params(self, sample_time_s: float, u_min_v: float = -DEFAULT_RANGE_V,
               u_max_v: float = DEFAULT_RANGE_V) -> np.ndarray:
        """The kernel's parameter vector (``PARAM_NAMES`` order) for a sample time and range."""
        t = positive("sample_time_s", sample_time_s)
        lo, hi = output_range(u_min_v, u_max_v)
        return np.array([self.k_d, self.d, self.k_t, t, lo, hi])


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
    w = positive("omega_n_rad_s", omega_n_rad_s)
    z = positive("zeta", zeta)
    s2 = positive("sigma", sigma) ** 2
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


def tuning_rule(omega_n_rad_s: float, zeta: float, sigma: float,
                rig: RigContext) -> np.ndarray:
    """Eq. 16 for the estimate, at the rig's sample time and DAC range."""
    return tune_irc(omega_n_rad_s, zeta, sigma).params(rig.sample_time_s, rig.dac_min_v,
                                                       rig.dac_max_v)


def default_params() -> np.ndarray:
    """The law switched off: all gains 0, so ``u`` holds 0."""
    return np.array([0.0, 0.0, 0.0, _DEFAULT_SAMPLE_TIME_S, -DEFAULT_RANGE_V, DEFAULT_RANGE_V])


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
    if pushes_out(u, gain * (w - w_prev), u_lo, u_hi):
        w = w_prev
        u = inertia * u_prev + gain * (y + w)
    u = clip(u, u_lo, u_hi)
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
    check_model_tuning(t_s, sample_time_s, u_lo, u_hi)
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


LAW = ControlLaw(name="irc", law_id=1, param_names=PARAM_NAMES, param_units=PARAM_UNITS,
                 state_size=STATE_SIZE, default_params=default_params, step=step,
                 linear_model=linear_model, tuning_rule=tuning_rule, bumpless=bumpless)
