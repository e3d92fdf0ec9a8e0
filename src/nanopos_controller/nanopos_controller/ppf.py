"""PI with positive position feedback (PPF): the damping-control comparison law of seed 001.

Seed 001 compares its adaptive notch with PI plus positive position feedback (Sec. 2.2,
Fig. 1a; Sec. 5.2, Fig. 9, Table 2): an inner loop feeds the measured position back, positively,
through a second-order low-pass tuned near the resonance, which damps the mode, and an outer PI
tracks the reference::

    u = (k_p + k_i / s) (r - y) + gamma F(s) y,    F(s) = omega_f**2 / (s**2 + 2 zeta_f omega_f s
                                                                       + omega_f**2)

Around the one-mode stage of eq. 1 the inner loop is stable exactly when ``gamma G(0) < 1``,
whatever ``omega_f`` and ``zeta_f``. Per sample: the PI integral is trapezoidal (``pi_common``);
``F`` is the bilinear transform prewarped at ``omega_f`` (``k = 1 / tan(omega_f T / 2)``,
``D = k**2 + 2 zeta_f k + 1``)::

    b = [1, 2, 1] / D,    a1 = 2 (1 - k**2) / D,    a2 = (k**2 - 2 zeta_f k + 1) / D

run in direct form I on ``y``; ``u_k = v_k + gamma f_k`` clipped to the output range, the
integral integrating conditionally. At a retune the filter's history carries over and the
integral is set so that ``k_p' e_{k-1} + k_i' s' + gamma' f_{k-1} = u_{k-1}`` (unclipped).
``docs/seed001_control.md`` has the readings and the measurements.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from nanopos_common.checks import positive
from nanopos_common.jit import jit

from .contract import ControlLaw
from .pi_common import (
    DEFAULT_RANGE_V,
    check_filter,
    check_model_tuning,
    clip,
    integral_model,
    output_range,
    prewarp,
    pushes_out,
    trapezoid_integral,
)

if TYPE_CHECKING:
    from .rig_context import RigContext

__all__ = ["LAW", "PARAM_NAMES", "PARAM_UNITS", "STATE_NAMES", "STATE_SIZE", "PpfDesign",
           "SEED001_DESIGN", "default_params", "ppf_params", "ppf_coefficients", "step",
           "bumpless", "linear_model", "tuning_rule"]

PARAM_NAMES = ("k_p", "k_i", "ppf_gain", "ppf_omega_rad_s", "ppf_zeta", "sample_time_s",
               "u_min_v", "u_max_v")
"""``k_p`` (V/V) and ``k_i`` (V/(V s)) of the PI on ``e = r - y``; ``gamma`` (DAC volts per
sensor volt, positive feedback), ``omega_f`` (rad/s) and ``zeta_f`` of the PPF filter; the
sample time the kernel integrates with and the output range it clips to."""
PARAM_UNITS = ("V/V", "V/(V s)", "V/V", "rad/s", "1", "s", "V", "V")
STATE_NAMES = ("int_error_v_s", "error_v", "y_v", "y_prev_v", "filter_v", "filter_prev_v")
"""``s_{k-1}``, ``e_{k-1}``, ``y_{k-1}``, ``y_{k-2}``, ``f_{k-1}``, ``f_{k-2}``."""
STATE_SIZE = len(STATE_NAMES)

_INT, _ERROR, _Y1, _Y2, _F1, _F2 = range(STATE_SIZE)
_DEFAULT_SAMPLE_TIME_S = 1e-4  # the 10 kHz of seed 001, Sec. 5


@jit
def _coefficients(omega_rad_s, zeta, t):
    """``(b0, a1, a2)`` of ``F``, bilinear, prewarped at ``omega_rad_s`` (``b = b0 [1, 2, 1]``)."""
    k = prewarp(omega_rad_s, t)
    kk = k * k
    den = kk + 2.0 * zeta * k + 1.0
    return 1.0 / den, 2.0 * (1.0 - kk) / den, (kk - 2.0 * zeta * k + 1.0) / den


def ppf_coefficients(omega_rad_s: float, zeta: float, sample_time_s: float) -> np.ndarray:
    """The discrete PPF filter ``[b0, b1, b2, a1, a2]`` the kernel runs (module docstring)."""
    b0, a1, a2 = _coefficients(float(omega_rad_s), float(zeta), float(sample_time_s))
    return np.array([b0, 2.0 * b0, b0, a1, a2])


def ppf_params(filter_hz: float, *, ppf_zeta: float, ppf_gain: float, k_p: float, k_i: float,
               sample_time_s: float, u_min_v: float = -DEFAULT_RANGE_V,
               u_max_v: float = DEFAULT_RANGE_V) -> np.ndarray:
    """The kernel's parameter vector from design values.

    Parameters
    ----------
    filter_hz : float
        ``omega_f / 2 pi``, below the Nyquist frequency.
    ppf_zeta : float
        ``zeta_f`` > 0.
    ppf_gain : float
        ``gamma`` >= 0 (V/V); the inner loop is stable for ``gamma`` below the inverse static
        gain of the stage.
    k_p, k_i : float
        PI gains on ``e = r - y`` (V/V, V/(V s)), >= 0.
    sample_time_s : float
        The rig's sample time.
    u_min_v, u_max_v : float
        The output range (the rig's DAC range).

    Returns
    -------
    numpy.ndarray
        In the order of :data:`PARAM_NAMES`.

    Raises
    ------
    ValueError
        On a value out of range (named).
    """
    t = positive("sample_time_s", sample_time_s)
    omega = 2.0 * math.pi * positive("filter_hz", filter_hz)
    zeta = positive("ppf_zeta", ppf_zeta)
    check_filter("ppf", omega, zeta, t)
    gamma, k_p, k_i = (positive(name, value, allow_zero=True) for name, value in
                       (("ppf_gain", ppf_gain), ("k_p", k_p), ("k_i", k_i)))
    lo, hi = output_range(u_min_v, u_max_v)
    return np.array([k_p, k_i, gamma, omega, zeta, t, lo, hi])


@dataclasses.dataclass(frozen=True)
class PpfDesign:
    """PPF relative to the mode it damps, with PI gains fixed by design.

    ``gain_ratio`` is ``gamma G(0)``, the inner loop's DC gain (< 1 for stability);
    ``frequency_ratio`` is ``omega_f / omega_n``.
    """

    k_p: float
    k_i: float
    ppf_zeta: float
    gain_ratio: float
    frequency_ratio: float = 1.0

    def params(self, omega_n_rad_s: float, sigma: float, *, sample_time_s: float,
               u_min_v: float = -DEFAULT_RANGE_V,
               u_max_v: float = DEFAULT_RANGE_V) -> np.ndarray:
        """:func:`ppf_params` for the mode ``sigma**2 / (s**2 + ... + omega_n**2)``."""
        omega = positive("omega_n_rad_s", omega_n_rad_s)
        static_gain = positive("sigma", sigma) ** 2 / omega**2
        return ppf_params(self.frequency_ratio * omega / (2.0 * math.pi),
                          ppf_zeta=self.ppf_zeta, ppf_gain=self.gain_ratio / static_gain,
                          k_p=self.k_p, k_i=self.k_i, sample_time_s=sample_time_s,
                          u_min_v=u_min_v, u_max_v=u_max_v)


SEED001_DESIGN = PpfDesign(k_p=1.2, k_i=40.0, ppf_zeta=0.7, gain_ratio=0.9)
"""PI + PPF for the seed 001 stage (unit gain, ``zeta = 0.01``, 10 kHz), designed at 56 Hz and
kept through the change to 40 Hz. Chosen by ``scripts/reproduce_seed001_table2.py --search``
(``docs/seed001_control.md``)."""


def tuning_rule(omega_n_rad_s: float, zeta: float, sigma: float, rig: RigContext) -> np.ndarray:
    """PPF on the estimated mode (:data:`SEED001_DESIGN`); PI gains fixed by design."""
    return SEED001_DESIGN.params(omega_n_rad_s, sigma, sample_time_s=rig.sample_time_s,
                                 u_min_v=rig.dac_min_v, u_max_v=rig.dac_max_v)


def default_params() -> np.ndarray:
    """The law switched off: no gains, so ``u`` holds 0."""
    return np.array([0.0, 0.0, 0.0, 2.0 * math.pi * 100.0, 0.5, _DEFAULT_SAMPLE_TIME_S,
                     -DEFAULT_RANGE_V, DEFAULT_RANGE_V])


@jit
def step(params, state, r, y):
    """One sample: ``u_k = clip((k_p + k_i / s)(r_k - y_k) + gamma F y_k)``; see the module
    docstring."""
    k_p, k_i, gamma, omega, zeta = params[0], params[1], params[2], params[3], params[4]
    t, u_lo, u_hi = params[5], params[6], params[7]
    b0, a1, a2 = _coefficients(omega, zeta, t)
    e = r - y
    f = b0 * (y + 2.0 * state[_Y1] + state[_Y2]) - a1 * state[_F1] - a2 * state[_F2]
    s_prev = state[_INT]
    s = trapezoid_integral(s_prev, e, state[_ERROR], k_i, t)
    feedback = gamma * f
    w = k_p * e + k_i * s + feedback
    if pushes_out(w, k_i * (s - s_prev), u_lo, u_hi):
        s = s_prev
        w = k_p * e + k_i * s + feedback
    state[_INT] = s
    state[_ERROR] = e
    state[_Y2] = state[_Y1]
    state[_Y1] = y
    state[_F2] = state[_F1]
    state[_F1] = f
    return clip(w, u_lo, u_hi)


def bumpless(old_params: np.ndarray, new_params: np.ndarray, state: np.ndarray) -> np.ndarray:
    """State for ``new_params`` under which the unclipped output and the filter carry over.

    Parameters
    ----------
    old_params, new_params : numpy.ndarray
        Tunings in the order of :data:`PARAM_NAMES`.
    state : numpy.ndarray
        The state after the last sample under ``old_params``; not modified.

    Returns
    -------
    numpy.ndarray
        The state to start ``new_params`` from: the integral set so that
        ``k_p' e_{k-1} + k_i' s' + gamma' f_{k-1}`` is the old law's last unclipped output
        (0 without integral action), the rest unchanged.
    """
    new_state = np.array(state, dtype=float)
    error, f = state[_ERROR], state[_F1]
    last = old_params[0] * error + old_params[1] * state[_INT] + old_params[2] * f
    k_p, k_i, gamma = new_params[0], new_params[1], new_params[2]
    new_state[_INT] = (last - k_p * error - gamma * f) / k_i if k_i != 0.0 else 0.0
    return new_state


def linear_model(params: np.ndarray, sample_time_s: float):
    """The kernel's per-sample arithmetic, unsaturated, as a discrete state space.

    State ``x_k = [s_{k-1}, e_{k-1}, y_{k-1}, y_{k-2}, f_{k-1}, f_{k-2}]`` (:data:`STATE_NAMES`),
    inputs ``[r_k, y_k]``::

        x_{k+1} = A x_k + B [r_k, y_k],   u_k = C x_k + D [r_k, y_k]

    Without integral action (``k_i = 0``) the kernel holds ``s`` at 0 and so does the model.

    Parameters
    ----------
    params : numpy.ndarray
        The kernel's parameter vector (:data:`PARAM_NAMES`).
    sample_time_s : float
        The rig's sample time; it must be the one the tuning was made for.

    Returns
    -------
    tuple of numpy.ndarray
        ``(A (6, 6), B (6, 2), C (6,), D (2,))``.

    Raises
    ------
    ValueError
        If the tuning's sample time differs from ``sample_time_s``, its output range is empty,
        the filter is not below the Nyquist frequency or ``zeta_f`` is not positive.
    """
    k_p, k_i, gamma, omega, zeta, t, u_lo, u_hi = (float(p) for p in params)
    check_model_tuning(t, sample_time_s, u_lo, u_hi)
    check_filter("ppf", omega, zeta, t)
    b0, a1, a2 = _coefficients(omega, zeta, t)
    a_f = np.array([0.0, 0.0, 2.0 * b0, b0, -a1, -a2])
    b_f = np.array([0.0, b0])
    a_s, b_s = integral_model(k_i, t, STATE_SIZE, _INT, _ERROR)
    c = k_i * a_s + gamma * a_f
    d = k_p * np.array([1.0, -1.0]) + k_i * b_s + gamma * b_f
    a = np.zeros((STATE_SIZE, STATE_SIZE))
    b = np.zeros((STATE_SIZE, 2))
    a[_INT], b[_INT] = a_s, b_s
    b[_ERROR] = 1.0, -1.0
    b[_Y1, 1] = 1.0
    a[_Y2, _Y1] = 1.0
    a[_F1], b[_F1] = a_f, b_f
    a[_F2, _F1] = 1.0
    return a, b, c, d


LAW = ControlLaw(name="ppf", law_id=4, param_names=PARAM_NAMES, param_units=PARAM_UNITS,
                 state_size=STATE_SIZE, default_params=default_params, step=step,
                 linear_model=linear_model, tuning_rule=tuning_rule, bumpless=bumpless)
