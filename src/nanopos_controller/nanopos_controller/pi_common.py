"""What the PI-based laws share: the PI integral, the prewarped bilinear transform, the output
range and the checks of a tuning against the rig.

The PI laws of seed 001 (``notch.py``: PI + notch and PI + adaptive notch; ``ppf.py``: PI +
positive position feedback) integrate the error trapezoidally, the bilinear transform of
``k_p + k_i / s``::

    s_k = s_{k-1} + T (e_k + e_{k-1}) / 2,      v_k = k_p e_k + k_i s_k

integrate conditionally (a sample whose increment would push an output already beyond a limit
further out leaves ``s`` unchanged) and discretise their second-order filters by the bilinear
transform prewarped at the filter's frequency, ``s -> c (1 - z**-1) / (1 + z**-1)`` with
``c = omega / tan(omega T / 2)``. Every law with an output range (``irc.py`` and
``pi2_law.py`` too) checks it and its sample time the same way, here.
"""
from __future__ import annotations

import math

import numpy as np

from nanopos_common.checks import finite
from nanopos_common.jit import jit

__all__ = ["DEFAULT_RANGE_V", "output_range", "check_model_tuning", "check_filter", "prewarp",
           "trapezoid_integral", "pushes_out", "clip", "integral_model"]

DEFAULT_RANGE_V = 10.0
"""+-10 V, the DAC range of the rig's default converters: the laws' default output range."""


def output_range(u_min_v, u_max_v) -> tuple[float, float]:
    """``(u_min_v, u_max_v)`` as floats; ``ValueError`` unless finite with ``u_min_v < u_max_v``."""
    lo, hi = finite("u_min_v", u_min_v), finite("u_max_v", u_max_v)
    if not lo < hi:
        raise ValueError(f"output range must have u_min_v < u_max_v, got [{lo!r}, {hi!r}]")
    return lo, hi


def check_model_tuning(tuning_sample_time_s: float, sample_time_s: float, u_lo: float,
                       u_hi: float) -> None:
    """The checks every ``linear_model`` starts with: the tuning was made for the rig's sample
    time and its output range is not empty; ``ValueError`` with the reason otherwise."""
    if not math.isclose(tuning_sample_time_s, sample_time_s, rel_tol=1e-9):
        raise ValueError(f"tuning was made for sample_time_s={tuning_sample_time_s!r}, the rig "
                         f"runs at {sample_time_s!r}")
    if not u_lo < u_hi:
        raise ValueError(f"output range needs u_min_v < u_max_v, got [{u_lo!r}, {u_hi!r}]")


def check_filter(prefix: str, omega_rad_s: float, zeta: float, sample_time_s: float) -> None:
    """A second-order filter ``{prefix}_omega_rad_s``, ``{prefix}_zeta`` the bilinear transform
    can place: below the Nyquist frequency, with positive damping."""
    if not 0.0 < omega_rad_s < math.pi / sample_time_s:
        raise ValueError(f"{prefix}_omega_rad_s must be in (0, {math.pi / sample_time_s!r}) "
                         f"(below the Nyquist frequency), got {omega_rad_s!r}")
    if not zeta > 0.0:
        raise ValueError(f"{prefix}_zeta must be > 0, got {zeta!r}")


@jit
def prewarp(omega_rad_s, t):
    """``k = 1 / tan(omega T / 2)``: ``s = omega k (1 - z**-1) / (1 + z**-1)`` maps
    ``j omega`` onto the unit circle at ``omega T`` exactly."""
    return 1.0 / math.tan(0.5 * omega_rad_s * t)


@jit
def trapezoid_integral(s_prev, e, e_prev, k_i, t):
    """``s_k = s_{k-1} + T (e_k + e_{k-1}) / 2``; held at 0 without integral action."""
    return s_prev + 0.5 * t * (e + e_prev) if k_i != 0.0 else 0.0


@jit
def pushes_out(value, push, lo, hi):
    """Whether an increment ``push`` of ``value`` pushes it further beyond a limit it is past
    (conditional integration: such an increment is not taken)."""
    return (value > hi and push > 0.0) or (value < lo and push < 0.0)


@jit
def clip(value, lo, hi):
    """``value`` limited to ``[lo, hi]``."""
    if value > hi:
        return hi
    if value < lo:
        return lo
    return value


def integral_model(k_i: float, t: float, state_size: int, integral: int,
                   error: int) -> tuple[np.ndarray, np.ndarray]:
    """The rows of :func:`trapezoid_integral` in a linear model: ``s_k = a x_k + b [r_k, y_k]``
    for a state ``x_k`` holding ``s_{k-1}`` at index ``integral`` and ``e_{k-1}`` at ``error``
    (``e = r - y``); zero rows without integral action."""
    a_s, b_s = np.zeros(state_size), np.zeros(2)
    if k_i != 0.0:
        a_s[integral], a_s[error] = 1.0, 0.5 * t
        b_s[:] = 0.5 * t, -0.5 * t
    return a_s, b_s
