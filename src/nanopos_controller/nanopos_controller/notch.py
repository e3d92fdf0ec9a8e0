"""PI with a notch filter in series: the fixed notch (NF) and the adaptive notch (ANF) of seed 001.

Seed 001 (Huang and Li, *Adaptive Notch Filter for Piezo-Actuated Nanopositioning System via
Position and Online Estimate Dual-Mode*) places a notch between a PI controller and the stage
(Fig. 1b, Fig. 5) to cancel the lightly damped resonance of eq. 1. The controller is
``u = H(s) (k_p + k_i / s) (r - y)`` with the notch of eq. 2,

    H(s) = (s**2 + 2 xi_z omega_n s + omega_n**2) / (s**2 + 2 xi_n omega_n s + omega_n**2)

and ``xi_z = depth * xi_n``, so that ``depth = |H(j omega_n)|`` (0: eq. 2 as printed; 1: no
notch). The fixed notch (law ``notch``) and the adaptive one (law ``anf``) are this one kernel:
the ANF's ``omega_n(t)`` is a tuning parameter its rule sets from the estimate, swapped
bumplessly at a block boundary (Sec. 4 analyses the ANF as a non-adaptive NF between phases).

Per sample: the PI integral is trapezoidal (``pi_common``), ``v_k = k_p e_k + k_i s_k``; the
notch is the bilinear transform prewarped at its centre, with ``k = 1 / tan(omega_n T / 2)``
and ``D = k**2 + 2 xi_n k + 1``::

    b0 = (k**2 + 2 xi_z k + 1) / D,  b1 = 2 (1 - k**2) / D,  b2 = (k**2 - 2 xi_z k + 1) / D
    a1 = 2 (1 - k**2) / D,           a2 = (k**2 - 2 xi_n k + 1) / D

run in direct form I, ``w_k = b0 v_k + b1 v_{k-1} + b2 v_{k-2} - a1 w_{k-1} - a2 w_{k-2}``;
``u_k`` is ``w_k`` clipped to the output range, and the integral integrates conditionally. At a
retune the notch's history carries over and ``s`` is set so that ``k_p' e_{k-1} + k_i' s' =
v_{k-1}``. ``docs/seed001_control.md`` has the readings and the measurements.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from nanopos_common.checks import finite, positive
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

__all__ = ["NOTCH_LAW", "ANF_LAW", "PARAM_NAMES", "PARAM_UNITS", "STATE_NAMES", "STATE_SIZE",
           "NotchDesign", "SEED001_ANF_DESIGN", "SEED001_NF_DESIGN", "default_params",
           "notch_params", "notch_coefficients", "step", "bumpless", "linear_model",
           "anf_rule", "notch_rule"]

PARAM_NAMES = ("k_p", "k_i", "notch_omega_rad_s", "notch_zeta", "notch_depth", "sample_time_s",
               "u_min_v", "u_max_v")
"""``k_p`` (V/V) and ``k_i`` (V/(V s)) of the PI on ``e = r - y``; the notch's centre
``omega_n`` (rad/s), its pole damping ``xi_n`` (the width: the -3 dB band is about
``2 xi_n omega_n`` wide) and its depth ``|H(j omega_n)|`` (0 for eq. 2); the sample time the
kernel integrates with and the output range it clips to."""
PARAM_UNITS = ("V/V", "V/(V s)", "rad/s", "1", "1", "s", "V", "V")
STATE_NAMES = ("int_error_v_s", "error_v", "pi_v", "pi_prev_v", "notch_v", "notch_prev_v")
"""``s_{k-1}``, ``e_{k-1}``, ``v_{k-1}``, ``v_{k-2}``, ``w_{k-1}``, ``w_{k-2}``."""
STATE_SIZE = len(STATE_NAMES)

_INT, _ERROR, _V1, _V2, _W1, _W2 = range(STATE_SIZE)
_DEFAULT_SAMPLE_TIME_S = 1e-4  # the 10 kHz of seed 001, Sec. 5


@jit
def _coefficients(omega_rad_s, zeta, depth, t):
    """``(b0, b1, b2, a1, a2)`` of eq. 2, bilinear, prewarped at ``omega_rad_s``."""
    k = prewarp(omega_rad_s, t)
    kk = k * k
    zero = 2.0 * depth * zeta * k
    pole = 2.0 * zeta * k
    den = kk + pole + 1.0
    middle = 2.0 * (1.0 - kk) / den
    return (kk + zero + 1.0) / den, middle, (kk - zero + 1.0) / den, middle, \
        (kk - pole + 1.0) / den


def notch_coefficients(omega_rad_s: float, zeta: float, depth: float,
                       sample_time_s: float) -> np.ndarray:
    """The discrete notch ``[b0, b1, b2, a1, a2]`` (module docstring) the kernel runs.

    Parameters
    ----------
    omega_rad_s, zeta, depth : float
        ``omega_n``, ``xi_n`` and ``xi_z / xi_n`` of eq. 2.
    sample_time_s : float
        The rig's sample time.

    Returns
    -------
    numpy.ndarray
        ``H(z) = (b0 + b1 z**-1 + b2 z**-2) / (1 + a1 z**-1 + a2 z**-2)``.
    """
    return np.array(_coefficients(float(omega_rad_s), float(zeta), float(depth),
                                  float(sample_time_s)))


def notch_params(centre_hz: float, *, k_p: float, k_i: float, notch_zeta: float,
                 notch_depth: float = 0.0, sample_time_s: float,
                 u_min_v: float = -DEFAULT_RANGE_V,
                 u_max_v: float = DEFAULT_RANGE_V) -> np.ndarray:
    """The kernel's parameter vector from design values.

    Parameters
    ----------
    centre_hz : float
        The notch centre ``omega_n / 2 pi`` of eq. 2: the designed resonance for ``notch``,
        the estimated one for ``anf``.
    k_p, k_i : float
        PI gains on ``e = r - y`` (V/V, V/(V s)), >= 0.
    notch_zeta : float
        ``xi_n`` of eq. 2, > 0.
    notch_depth : float
        ``|H(j omega_n)|`` in [0, 1]: 0 is eq. 2.
    sample_time_s : float
        The rig's sample time; the centre must lie below its Nyquist frequency.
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
    omega = 2.0 * math.pi * positive("centre_hz", centre_hz)
    zeta = positive("notch_zeta", notch_zeta)
    check_filter("notch", omega, zeta, t)
    depth = finite("notch_depth", notch_depth)
    if not 0.0 <= depth <= 1.0:
        raise ValueError(f"notch_depth must be in [0, 1], got {notch_depth!r}")
    gains = [positive(name, value, allow_zero=True) for name, value in (("k_p", k_p),
                                                                          ("k_i", k_i))]
    lo, hi = output_range(u_min_v, u_max_v)
    return np.array([gains[0], gains[1], omega, zeta, depth, t, lo, hi])


@dataclasses.dataclass(frozen=True)
class NotchDesign:
    """The design values a centre frequency is combined with (PI gains fixed by design)."""

    k_p: float
    k_i: float
    notch_zeta: float
    notch_depth: float = 0.0

    def params(self, centre_hz: float, *, sample_time_s: float,
               u_min_v: float = -DEFAULT_RANGE_V,
               u_max_v: float = DEFAULT_RANGE_V) -> np.ndarray:
        """:func:`notch_params` with this design at ``centre_hz``."""
        return notch_params(centre_hz, k_p=self.k_p, k_i=self.k_i, notch_zeta=self.notch_zeta,
                            notch_depth=self.notch_depth, sample_time_s=sample_time_s,
                            u_min_v=u_min_v, u_max_v=u_max_v)


SEED001_ANF_DESIGN = NotchDesign(k_p=0.0, k_i=100.0, notch_zeta=0.7)
"""PI + adaptive notch for the seed 001 stage (unit gain, ``zeta = 0.01``, 10 kHz), the notch on
the resonance. Chosen by ``scripts/reproduce_seed001_table2.py --search``
(``docs/seed001_control.md``) among designs that keep a modulus margin of 0.1 with the notch 5 %
off the resonance: higher gains are unstable once the notch sits 1 % above it, which the check
``decide`` runs (the notch on the estimate) cannot see."""
SEED001_NF_DESIGN = NotchDesign(k_p=0.0, k_i=20.0, notch_zeta=1.0)
"""PI + fixed notch for the seed 001 stage, designed at 56 Hz and kept through the change to
40 Hz. Chosen as :data:`SEED001_ANF_DESIGN`, but the loop must also pass the stability check
with the resonance moved to 40 Hz, which leaves only low gains."""


def anf_rule(omega_n_rad_s: float, zeta: float, sigma: float, rig: RigContext) -> np.ndarray:
    """Seed 001, eq. 2 with ``omega_n`` = the estimate; PI and notch width fixed by design."""
    return SEED001_ANF_DESIGN.params(omega_n_rad_s / (2.0 * math.pi),
                                     sample_time_s=rig.sample_time_s, u_min_v=rig.dac_min_v,
                                     u_max_v=rig.dac_max_v)


def notch_rule(omega_n_rad_s: float, zeta: float, sigma: float, rig: RigContext) -> np.ndarray:
    """The fixed notch designed at the given mode (an initial tuning; never a retune)."""
    return SEED001_NF_DESIGN.params(omega_n_rad_s / (2.0 * math.pi),
                                    sample_time_s=rig.sample_time_s, u_min_v=rig.dac_min_v,
                                    u_max_v=rig.dac_max_v)


def default_params() -> np.ndarray:
    """The law switched off: no gains (``u`` holds 0) and no notch (depth 1)."""
    return np.array([0.0, 0.0, 2.0 * math.pi * 100.0, 0.5, 1.0, _DEFAULT_SAMPLE_TIME_S,
                     -DEFAULT_RANGE_V, DEFAULT_RANGE_V])


@jit
def step(params, state, r, y):
    """One sample: ``u_k = clip(H (k_p + k_i / s) (r_k - y_k))``; see the module docstring."""
    k_p, k_i, omega, zeta, depth = params[0], params[1], params[2], params[3], params[4]
    t, u_lo, u_hi = params[5], params[6], params[7]
    b0, b1, b2, a1, a2 = _coefficients(omega, zeta, depth, t)
    e = r - y
    s_prev = state[_INT]
    s = trapezoid_integral(s_prev, e, state[_ERROR], k_i, t)
    history = b1 * state[_V1] + b2 * state[_V2] - a1 * state[_W1] - a2 * state[_W2]
    v = k_p * e + k_i * s
    w = b0 * v + history
    if pushes_out(w, b0 * k_i * (s - s_prev), u_lo, u_hi):
        s = s_prev
        v = k_p * e + k_i * s
        w = b0 * v + history
    state[_INT] = s
    state[_ERROR] = e
    state[_V2] = state[_V1]
    state[_V1] = v
    state[_W2] = state[_W1]
    state[_W1] = w
    return clip(w, u_lo, u_hi)


def bumpless(old_params: np.ndarray, new_params: np.ndarray, state: np.ndarray) -> np.ndarray:
    """State for ``new_params`` under which the PI output and the notch's history carry over.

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
        ``k_p' e_{k-1} + k_i' s' = v_{k-1}`` (0 without integral action), the rest unchanged.
    """
    new_state = np.array(state, dtype=float)
    k_p, k_i = new_params[0], new_params[1]
    new_state[_INT] = (state[_V1] - k_p * state[_ERROR]) / k_i if k_i != 0.0 else 0.0
    return new_state


def resume(params: np.ndarray, state: np.ndarray, drive_v: float) -> np.ndarray:
    """State from which the law continues the drive ``drive_v`` with no error: the PI's
    integral at ``drive_v / k_i``, its error history zero, the PI output's and the notch's
    histories at ``drive_v`` (the notch passes a constant unchanged). The POEDM switch back to
    closed loop (seed 001, Algorithm 1) is then bumpless: the set-aside history is ``t_o``
    old and resuming it kicks the stage by the reference's travel meanwhile (docs/poedm.md).
    ``state`` is not modified."""
    k_i = params[1]
    new_state = np.zeros(STATE_SIZE)
    new_state[_INT] = drive_v / k_i if k_i != 0.0 else 0.0
    new_state[_V1] = new_state[_V2] = new_state[_W1] = new_state[_W2] = drive_v
    if k_i == 0.0:
        new_state[_V1] = new_state[_V2] = state[_V1]
        new_state[_W1] = new_state[_W2] = state[_W1]
    return new_state


def linear_model(params: np.ndarray, sample_time_s: float):
    """The kernel's per-sample arithmetic, unsaturated, as a discrete state space.

    State ``x_k = [s_{k-1}, e_{k-1}, v_{k-1}, v_{k-2}, w_{k-1}, w_{k-2}]`` (:data:`STATE_NAMES`),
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
        the centre is not below the Nyquist frequency, ``xi_n`` is not positive or the depth
        is negative.
    """
    k_p, k_i, omega, zeta, depth, t, u_lo, u_hi = (float(p) for p in params)
    check_model_tuning(t, sample_time_s, u_lo, u_hi)
    check_filter("notch", omega, zeta, t)
    if not depth >= 0.0:
        raise ValueError(f"notch_depth must be >= 0, got {depth!r}")
    b0, b1, b2, a1, a2 = _coefficients(omega, zeta, depth, t)
    a_s, b_s = integral_model(k_i, t, STATE_SIZE, _INT, _ERROR)
    a_v = k_i * a_s
    b_v = k_p * np.array([1.0, -1.0]) + k_i * b_s
    a_w = b0 * a_v + np.array([0.0, 0.0, b1, b2, -a1, -a2])
    b_w = b0 * b_v
    a = np.zeros((STATE_SIZE, STATE_SIZE))
    b = np.zeros((STATE_SIZE, 2))
    a[_INT], b[_INT] = a_s, b_s
    b[_ERROR] = 1.0, -1.0
    a[_V1], b[_V1] = a_v, b_v
    a[_V2, _V1] = 1.0
    a[_W1], b[_W1] = a_w, b_w
    a[_W2, _W1] = 1.0
    return a, b, a_w.copy(), b_w.copy()


def _law(name: str, law_id: int, rule, fixed_reason: str = "") -> ControlLaw:
    return ControlLaw(name=name, law_id=law_id, param_names=PARAM_NAMES,
                      param_units=PARAM_UNITS, state_size=STATE_SIZE,
                      default_params=default_params, step=step, linear_model=linear_model,
                      tuning_rule=rule, bumpless=bumpless, fixed_reason=fixed_reason,
                      resume=resume)


NOTCH_LAW = _law("notch", 2, notch_rule,
                 fixed_reason="fixed notch: the notch law keeps its designed centre and is not "
                              "retuned from estimates (scheme anf follows them)")
"""Seed 001's fixed notch (NF): its rule designs it for a mode, ``decide`` never retunes it."""
ANF_LAW = _law("anf", 3, anf_rule)
"""Seed 001's adaptive notch (ANF): the same kernel, its centre retuned from the estimate."""
