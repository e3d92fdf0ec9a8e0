"""Algebraic estimator of one lightly damped mode with EWMA/EWMSTD re-initiation (seed 000).

The model is seed 000, eq. 1: ``y'' + 2 zeta omega_n y' + omega_n**2 y = sigma**2 u``. Inside an
estimation window that starts at ``t = 0``, the filters of eq. 7 (here in closed form from the
running moments ``M_p = int_0^t tau**p y dtau`` and ``U_p`` of ``u``)

    ``q = t U_2 - U_3``, ``beta = 2 t M_0 - 6 M_1 + t**2 y``, ``xi = 3 M_2 - 2 t M_1``,
    ``eta = t M_2 - M_3``

turn it into the linear relation of eq. 6, ``q = A beta + B xi + C eta`` (``A, B, C`` of
eq. 8). The least-squares integrals of eq. 10 are accumulated from the window start and solved
at every sample; eq. 11 (with signed roots ``r(x) = sign(x) sqrt|x|``) gives
``sigma = 1 / r(A)``, ``omega_n = r(C / A)``, ``zeta = B / (2 r(A C))``. The EWMA and EWMSTD
of eqs. 12-13 feed the criterion of eq. 14, ``S_omega_n / |Z_omega_n| <= delta`` with
``Z_omega_n, Z_sigma, Z_zeta > 0``; a window that meets it reports its ``Z`` values (eq. 15),
one that has not after ``reset_time_s`` (T_r) is abandoned, and either way a new window starts
at the current sample. ``integration_order = nu`` generalises the ``s**-2`` of eq. 4 to
``s**-nu``.

``variant="paper"`` is the method as printed; ``"refined"`` (the default) adds our departures
(integration order 3, Adams-Moulton rule, zero-order input hold, zeta tolerance, excitation
and misfit checks on a converged window, other criterion constants); ``"fast"`` swaps eq. 14's
EWMA for the moving window of the paper's ref. [17] (``convergence="moving_window"``: ``Z``
and ``S`` the mean and standard deviation of the last ``window_samples`` estimates of eq. 11).
Every setting can be overridden on its own.

The readings of the paper settled here, the departures and why, the moving-window reading and
the measured figures: docs/algebraic_estimator.md.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from nanopos_common.checks import positive

from .bookkeeping import (
    ACCEPTED,
    INVALID,
    NON_FINITE,
    OWN_CAUSES,
    RestartBookkeeping,
    block_arrays,
    cause_table,
    count_restart,
    kernel,
    next_sample,
    starts_invalid_run,
)

__all__ = ["AlgebraicSettings", "AlgebraicEstimator", "ConvergenceTrace", "Estimate",
           "RunningValues", "convergence_trace", "estimate_parameters", "make_settings",
           "VARIANTS", "CONVERGENCE_RULES", "MAX_WINDOW_SAMPLES"]

# --- per-sample kernel --------------------------------------------------------------------
# Float state layout.
_Y_PREV = 0          # y of the three previous samples, newest first (3 slots)
_U_PREV = 3          # u of the previous sample
_M = 4               # moments M_0..M_5 of y over the window (6 slots)
_U = 10              # moments U_0..U_5 of u over the window (6 slots)
_SUM = 16            # running sums of the products beta*beta, beta*xi, beta*eta, xi*xi,
                     # xi*eta, eta*eta, beta*q, xi*q, eta*q, q*q over the window (10 slots)
_Z_OMEGA = 26        # EWMA of omega_n (eq. 12), per-sample units
_S2_OMEGA = 27       # squared EWMSTD of omega_n (eq. 13)
_Z_SIGMA = 28        # EWMA of sigma, per-sample units
_Z_ZETA = 29         # EWMA of zeta
_S2_ZETA = 30        # squared EWMSTD of zeta
_WINDOW_FIRST = _M   # slots _WINDOW_FIRST.._WINDOW_LAST - 1 are cleared when a window opens
_WINDOW_LAST = 31
_LAST_MISFIT = 31    # misfit and excitation of the last refused window
_LAST_EXCITATION = 32
_N_FLOAT_STATE = 33

# The estimator's own slots of the integer state (the others: bookkeeping.py).
_N = 0               # sample index inside the window (-1: no window, the next sample opens one)
_HISTORY = 1         # number of valid previous samples (0..3)
_COUNT = 2           # number of EWMA updates in this window (i of eq. 12)

# Its own causes of a re-initiation.
_TIMEOUT, _UNEXCITED, _MISFIT = OWN_CAUSES
_CAUSES = cause_table("timeout", "unexcited", "misfit")

# Columns of an accepted estimate in the kernel's output.
(_OUT_SAMPLE, _OUT_OMEGA, _OUT_SIGMA, _OUT_ZETA, _OUT_N, _OUT_RATIO, _OUT_MISFIT,
 _OUT_EXCITATION) = range(8)
_N_OUT = 8
_N_TRACE = 6         # columns of the per-sample trace (see _estimate_block)


@kernel
def _repeated_integral(moments, order, power, t, current):
    """``int^order (t**power x)`` at window time ``t`` from the moments of ``x``.

    By Cauchy's formula ``int^m f = 1/(m-1)! sum_j C(m-1, j) (-1)**j t**(m-1-j) int tau**j f``;
    ``moments[p]`` holds ``int tau**p x``. ``order = 0`` is the signal itself,
    ``t**power * current``.
    """
    if order == 0:
        return t**power * current
    total = 0.0
    binomial = 1.0
    sign = 1.0
    for j in range(order):
        total += sign * binomial * t**(order - 1 - j) * moments[power + j]
        binomial = binomial * (order - 1 - j) / (j + 1)
        sign = -sign
    factorial = 1.0
    for j in range(2, order):
        factorial *= j
    return total / factorial


@kernel
def _integrate_moments(state, uk, yk, t, history, adams_moulton, zero_order, order):
    """Advance the moments of ``y`` and ``u`` from window time ``t - 1`` to ``t`` (samples)."""
    if adams_moulton and history >= 3:
        c0, c1, c2, c3 = 9.0 / 24.0, 19.0 / 24.0, -5.0 / 24.0, 1.0 / 24.0
    elif adams_moulton and history == 2:
        c0, c1, c2, c3 = 5.0 / 12.0, 8.0 / 12.0, -1.0 / 12.0, 0.0
    else:
        c0, c1, c2, c3 = 0.5, 0.5, 0.0, 0.0
    f0 = yk
    f1 = state[_Y_PREV]
    f2 = state[_Y_PREV + 1]
    f3 = state[_Y_PREV + 2]
    for p in range(order + 2):
        state[_M + p] += c0 * f0 + c1 * f1 + c2 * f2 + c3 * f3
        f0 *= t
        f1 *= t - 1.0
        f2 *= t - 2.0
        f3 *= t - 3.0
    u_prev = state[_U_PREV]
    power_now = t * t
    power_before = (t - 1.0) * (t - 1.0)
    for p in range(2, order + 2):
        if zero_order:
            # u_prev is held over [t - 1, t): int tau**p dtau exactly.
            state[_U + p] += u_prev * (power_now * t - power_before * (t - 1.0)) / (p + 1)
        else:
            state[_U + p] += 0.5 * (power_now * uk + power_before * u_prev)
        power_now *= t
        power_before *= t - 1.0


@kernel
def _solve_normal_equations(p11, p12, p13, p22, p23, p33, r1, r2, r3):
    """``(solvable, A, B, C)`` of eq. 10, scaled to a unit diagonal and solved by cofactors."""
    if not (p11 > 0.0 and p22 > 0.0 and p33 > 0.0):
        return False, 0.0, 0.0, 0.0
    d1 = 1.0 / math.sqrt(p11)
    d2 = 1.0 / math.sqrt(p22)
    d3 = 1.0 / math.sqrt(p33)
    a12 = p12 * d1 * d2
    a13 = p13 * d1 * d3
    a23 = p23 * d2 * d3
    b1 = r1 * d1
    b2 = r2 * d2
    b3 = r3 * d3
    c11 = 1.0 - a23 * a23
    c12 = a13 * a23 - a12
    c13 = a12 * a23 - a13
    c22 = 1.0 - a13 * a13
    c23 = a12 * a13 - a23
    c33 = 1.0 - a12 * a12
    det = c11 + a12 * c12 + a13 * c13
    if not det > 1e-14:
        return False, 0.0, 0.0, 0.0
    a = d1 * (c11 * b1 + c12 * b2 + c13 * b3) / det
    b = d2 * (c12 * b1 + c22 * b2 + c23 * b3) / det
    c = d3 * (c13 * b1 + c23 * b2 + c33 * b3) / det
    solvable = a * c != 0.0 and math.isfinite(a + b + c) and math.isfinite(c / a)
    return solvable, a, b, c


@kernel
def _signed_root(x):
    return math.copysign(math.sqrt(abs(x)), x)


@kernel
def _window_moments(values, count):
    """Mean and population variance (``ddof = 0``) of ``values[:count]``, two-pass."""
    total = 0.0
    for j in range(count):
        total += values[j]
    mean = total / count
    spread = 0.0
    for j in range(count):
        spread += (values[j] - mean) ** 2
    return mean, spread / count


@kernel
def _open_window(state, istate):
    for j in range(_WINDOW_FIRST, _WINDOW_LAST):
        state[j] = 0.0
    istate[_N] = 0
    istate[_COUNT] = 0


@kernel
def _reinitiate(state, istate, cause, sample):
    count_restart(istate, cause, sample)
    _open_window(state, istate)


@kernel
def _estimate_block(u, y, weights, int_settings, state, istate, out, ring, trace):
    """Run the estimator over one block, updating ``state``/``istate`` (and ``ring``) in place.

    ``weights = [lambda_1, lambda_2, delta, max_misfit, zeta_tolerance, min_excitation]``
    (negative: check off); ``int_settings = [T_r in samples, Adams-Moulton (1) or trapezoidal
    (0), zero-order (1) or linear (0) input hold, integration order, criterion (0: EWMA/EWMSTD
    of eqs. 12-13, 1: moving window), window length W]``. ``ring`` (3 x W) is the circular
    buffer of the moving window, ``i - 1`` modulo W being the slot of the i-th estimate of the
    window. Accepted estimates go to the rows of ``out``; returns their number. If ``trace``
    has a row per sample, each sample's ``[window n, omega_n, sigma, zeta (eq. 11), criterion
    centre of omega_n, S / |Z|]`` goes there (NaN where undefined), per-sample units.
    """
    lambda_1, lambda_2, delta = weights[0], weights[1], weights[2]
    max_misfit, zeta_tolerance, min_excitation = weights[3], weights[4], weights[5]
    n_reset = int_settings[0]
    adams_moulton = int_settings[1] == 1
    zero_order = int_settings[2] == 1
    order = int_settings[3]
    moving = int_settings[4] == 1
    width = int_settings[5]
    tracing = trace.shape[0] > 0
    ym = state[_M:_M + 6]
    um = state[_U:_U + 6]
    s = _SUM
    n_out = 0
    for k in range(u.shape[0]):
        uk = u[k]
        yk = y[k]
        if tracing:
            for j in range(_N_TRACE):
                trace[k, j] = math.nan
        sample = next_sample(istate)
        if not (math.isfinite(uk) and math.isfinite(yk)):
            if starts_invalid_run(istate):
                istate[_HISTORY] = 0
                _reinitiate(state, istate, NON_FINITE, sample)
                istate[_N] = -1
            continue
        istate[INVALID] = 0
        if istate[_N] < 0:
            _open_window(state, istate)
        else:
            n = istate[_N] + 1
            istate[_N] = n
            t = float(n)
            if tracing:
                trace[k, 0] = n
            _integrate_moments(state, uk, yk, t, istate[_HISTORY], adams_moulton, zero_order,
                               order)
            # The filters of eq. 7 (order 2) or their order-nu generalisation.
            beta = (2.0 * _repeated_integral(ym, order, 0, t, yk)
                    - 4.0 * _repeated_integral(ym, order - 1, 1, t, yk)
                    + _repeated_integral(ym, order - 2, 2, t, yk))
            xi = (-2.0 * _repeated_integral(ym, order, 1, t, yk)
                  + _repeated_integral(ym, order - 1, 2, t, yk))
            eta = _repeated_integral(ym, order, 2, t, yk)
            q = _repeated_integral(um, order, 2, t, uk)
            # Integrals of eq. 10 by the trapezoidal rule (the integrand is 0 at t = 0, so the
            # rule is the running sum less half the newest term).
            products = (beta * beta, beta * xi, beta * eta, xi * xi, xi * eta, eta * eta,
                        beta * q, xi * q, eta * q, q * q)
            for j in range(10):
                state[s + j] += products[j]
            p11 = state[s] - 0.5 * products[0]
            p12 = state[s + 1] - 0.5 * products[1]
            p13 = state[s + 2] - 0.5 * products[2]
            p22 = state[s + 3] - 0.5 * products[3]
            p23 = state[s + 4] - 0.5 * products[4]
            p33 = state[s + 5] - 0.5 * products[5]
            r1 = state[s + 6] - 0.5 * products[6]
            r2 = state[s + 7] - 0.5 * products[7]
            r3 = state[s + 8] - 0.5 * products[8]
            qq = state[s + 9] - 0.5 * products[9]
            solvable, a, b, c = _solve_normal_equations(p11, p12, p13, p22, p23, p33,
                                                        r1, r2, r3)
            converged = False
            if solvable:
                # Eq. 11 with signed roots (per-sample units), then eqs. 12 and 13.
                x_omega = _signed_root(c / a)
                x_sigma = 1.0 / _signed_root(a)
                x_zeta = b / (2.0 * _signed_root(a * c))
                i = istate[_COUNT] + 1
                istate[_COUNT] = i
                if moving:
                    # The moving-window criterion of the paper's ref. [17]: mean and standard
                    # deviation of the last W estimates, from a circular buffer.
                    slot = (i - 1) % width
                    ring[0, slot] = x_omega
                    ring[1, slot] = x_sigma
                    ring[2, slot] = x_zeta
                    filled = min(i, width)
                    mean_omega, var_omega = _window_moments(ring[0], filled)
                    mean_sigma, _ = _window_moments(ring[1], filled)
                    mean_zeta, var_zeta = _window_moments(ring[2], filled)
                    state[_Z_OMEGA] = mean_omega
                    state[_S2_OMEGA] = var_omega
                    state[_Z_SIGMA] = mean_sigma
                    state[_Z_ZETA] = mean_zeta
                    state[_S2_ZETA] = var_zeta
                elif i == 1:
                    state[_Z_OMEGA] = x_omega
                    state[_S2_OMEGA] = x_omega * x_omega
                    state[_Z_SIGMA] = x_sigma
                    state[_Z_ZETA] = x_zeta
                    state[_S2_ZETA] = x_zeta * x_zeta
                else:
                    z = lambda_1 * x_omega + (1.0 - lambda_1) * state[_Z_OMEGA]
                    state[_Z_OMEGA] = z
                    state[_S2_OMEGA] = (lambda_2 * (x_omega - z) ** 2
                                        + (1.0 - lambda_2) * state[_S2_OMEGA])
                    state[_Z_SIGMA] = lambda_1 * x_sigma + (1.0 - lambda_1) * state[_Z_SIGMA]
                    z = lambda_1 * x_zeta + (1.0 - lambda_1) * state[_Z_ZETA]
                    state[_Z_ZETA] = z
                    state[_S2_ZETA] = (lambda_2 * (x_zeta - z) ** 2
                                       + (1.0 - lambda_2) * state[_S2_ZETA])
                # Eq. 14, with the optional zeta condition.
                ratio = math.sqrt(state[_S2_OMEGA]) / abs(state[_Z_OMEGA])  # inf if Z = 0
                converged = (ratio <= delta and state[_Z_OMEGA] > 0.0 and state[_Z_SIGMA] > 0.0
                             and state[_Z_ZETA] > 0.0 and (not moving or i >= width))
                if tracing:
                    trace[k, 1] = x_omega
                    trace[k, 2] = x_sigma
                    trace[k, 3] = x_zeta
                    if not moving or i >= width:   # a partial window is not tested
                        trace[k, 4] = state[_Z_OMEGA]
                        trace[k, 5] = ratio
                if converged and zeta_tolerance >= 0.0:
                    converged = math.sqrt(state[_S2_ZETA]) <= zeta_tolerance * state[_Z_ZETA]
            if converged:
                # The refinements: share of the inertial term A beta in eq. 6 against the input
                # term q, and the equation error of eq. 9 at the solution against A beta.
                inertial = a * a * p11
                residual = max(0.0, inertial + b * b * p22 + c * c * p33
                               + 2.0 * (a * b * p12 + a * c * p13 + b * c * p23)
                               - 2.0 * (a * r1 + b * r2 + c * r3) + qq)
                misfit = math.sqrt(residual / inertial) if inertial > 0.0 else math.inf
                excitation = math.sqrt(inertial / qq) if qq > 0.0 else math.inf
                unexcited = min_excitation >= 0.0 and excitation < min_excitation
                if unexcited or (max_misfit >= 0.0 and not misfit <= max_misfit):
                    state[_LAST_MISFIT] = misfit
                    state[_LAST_EXCITATION] = excitation
                    _reinitiate(state, istate, _UNEXCITED if unexcited else _MISFIT, sample)
                else:
                    out[n_out, _OUT_SAMPLE] = sample
                    out[n_out, _OUT_OMEGA] = state[_Z_OMEGA]
                    out[n_out, _OUT_SIGMA] = state[_Z_SIGMA]
                    out[n_out, _OUT_ZETA] = state[_Z_ZETA]
                    out[n_out, _OUT_N] = n
                    out[n_out, _OUT_RATIO] = ratio
                    out[n_out, _OUT_MISFIT] = misfit
                    out[n_out, _OUT_EXCITATION] = excitation
                    n_out += 1
                    count_restart(istate, ACCEPTED, sample)
                    _open_window(state, istate)
            elif n >= n_reset:
                _reinitiate(state, istate, _TIMEOUT, sample)
        state[_Y_PREV + 2] = state[_Y_PREV + 1]
        state[_Y_PREV + 1] = state[_Y_PREV]
        state[_Y_PREV] = yk
        state[_U_PREV] = uk
        if istate[_HISTORY] < 3:
            istate[_HISTORY] += 1
    return n_out


# --- settings -----------------------------------------------------------------------------
VARIANTS = {
    "refined": dict(integration="adams_moulton", input_hold="zero_order", integration_order=3,
                    convergence="ewma", window_samples=12,
                    ewma_weight=0.2, ewmstd_weight=0.35, tolerance=2e-3, zeta_tolerance=0.2,
                    min_excitation=3e-4, max_misfit=3e-3),
    "paper": dict(integration="trapezoidal", input_hold="linear", integration_order=2,
                  convergence="ewma", window_samples=12,
                  ewma_weight=0.5, ewmstd_weight=0.5, tolerance=1e-3, zeta_tolerance=None,
                  min_excitation=None, max_misfit=None),
}
# "fast": the most accurate setting whose mean operation time on the 60 dB step is within one
# period of the X axis's 716 Hz mode, picked (and checked) by scripts/reproduce_seed000_pareto.py:
# the refined filters and checks with the moving window of ref. [17], W = 11, delta = 3.5e-3,
# no zeta tolerance. Its figures and its price: docs/algebraic_estimator.md.
VARIANTS["fast"] = dict(VARIANTS["refined"], convergence="moving_window", window_samples=11,
                        tolerance=3.5e-3, zeta_tolerance=None)
_INTEGRATION_RULES = ("trapezoidal", "adams_moulton")
_INPUT_HOLDS = ("linear", "zero_order")
CONVERGENCE_RULES = ("ewma", "moving_window")
MAX_WINDOW_SAMPLES = 4096


@dataclasses.dataclass(frozen=True)
class AlgebraicSettings:
    """Settings of the algebraic estimator (see :func:`make_settings` for their meaning)."""

    variant: str
    reset_time_s: float
    integration: str
    input_hold: str
    integration_order: int
    convergence: str
    window_samples: int
    ewma_weight: float
    ewmstd_weight: float
    tolerance: float
    zeta_tolerance: float | None
    min_excitation: float | None
    max_misfit: float | None


def _weight(key, value):
    """A weight of eqs. 12-13: a finite number in (0, 1]."""
    weight = positive(key, value)
    if weight > 1.0:
        raise ValueError(f"{key} must be <= 1, got {value!r}")
    return weight


def _optional(key, value):
    """A check's bound: a finite number > 0, or None for the check off."""
    return None if value is None else positive(key, value)


def _choice(key, value, choices):
    if value not in choices:
        raise ValueError(f"{key}={value!r}: must be one of {', '.join(map(repr, choices))}")
    return value


def make_settings(*, variant: str = "refined", reset_time_s: float = 0.015,
                  **overrides) -> AlgebraicSettings:
    """Validated settings: the defaults of ``variant``, with any of them overridden.

    Parameters
    ----------
    variant : {"refined", "paper", "fast"}
        ``"paper"`` is seed 000, Sec. II as printed; ``"refined"`` the default departures;
        ``"fast"`` the refined method with the moving window tuned to converge within one
        period (docs/algebraic_estimator.md).
    reset_time_s : float
        T_r: a window that has not converged after this time is abandoned (Sec. II-B).
    integration : {"adams_moulton", "trapezoidal"}
        Rule for the moments of ``y`` behind the filters of eq. 7.
    input_hold : {"zero_order", "linear"}
        How ``u`` behaves between samples when its moments are integrated.
    integration_order : int
        The power ``nu`` of ``s**-nu`` in eq. 4 (2 in the paper; 2, 3 or 4).
    convergence : {"ewma", "moving_window"}
        The convergence criterion. ``"ewma"``: eq. 14 on the EWMA and EWMSTD of eqs. 12-13
        (the paper's). ``"moving_window"``: the criterion of the paper's ref. [17], eq. 14
        with ``Z`` and ``S`` the mean and standard deviation (``ddof = 0``) of the last
        ``window_samples`` estimates of eq. 11, held in a circular buffer, tested once the
        buffer is full; an accepted window reports the buffer's means (eq. 15).
    window_samples : int
        W, the moving window's length in estimates (samples), 2..4096; used only by
        ``convergence="moving_window"``.
    ewma_weight, ewmstd_weight : float
        lambda_1 of eq. 12 and lambda_2 of eq. 13, in (0, 1]; used only by
        ``convergence="ewma"``.
    tolerance : float
        delta of eq. 14.
    zeta_tolerance : float or None
        Largest ``S_zeta / Z_zeta`` of an accepted window (eqs. 12-13 applied to zeta); None
        disables the check.
    min_excitation : float or None
        Smallest RMS of the inertial term ``A beta`` relative to the RMS of ``q`` (eq. 6) over
        a converged window; below it the window is refused. None disables the check.
    max_misfit : float or None
        Largest RMS equation error of eq. 9 at the solution relative to the RMS of ``A beta``
        over a converged window; above it the window is refused. None disables the check. The
        default is set for ``integration_order=3``: at order 2 ``beta`` holds ``t**2 y``
        itself, noise and higher modes unfiltered, and good windows leave about ten times the
        misfit.

    Raises
    ------
    ValueError
        On an unknown key (named) or an invalid value (key and value named, with the reason).
    """
    _choice("variant", variant, tuple(VARIANTS))
    values = dict(VARIANTS[variant])
    for key, value in overrides.items():
        if key not in values:
            known = ", ".join(["variant", "reset_time_s", *values])
            raise ValueError(f"unknown setting {key!r} (known: {known})")
        values[key] = value
    order = values["integration_order"]
    if (isinstance(order, bool) or not isinstance(order, (int, np.integer))
            or order not in (2, 3, 4)):
        raise ValueError(f"integration_order={order!r}: must be the integer 2, 3 or 4")
    width = values["window_samples"]
    if (isinstance(width, bool) or not isinstance(width, (int, np.integer))
            or not 2 <= width <= MAX_WINDOW_SAMPLES):
        raise ValueError(f"window_samples={width!r}: must be an integer in "
                         f"2..{MAX_WINDOW_SAMPLES}")
    return AlgebraicSettings(
        variant=variant,
        reset_time_s=positive("reset_time_s", reset_time_s),
        integration=_choice("integration", values["integration"], _INTEGRATION_RULES),
        input_hold=_choice("input_hold", values["input_hold"], _INPUT_HOLDS),
        integration_order=int(order),
        convergence=_choice("convergence", values["convergence"], CONVERGENCE_RULES),
        window_samples=int(width),
        ewma_weight=_weight("ewma_weight", values["ewma_weight"]),
        ewmstd_weight=_weight("ewmstd_weight", values["ewmstd_weight"]),
        tolerance=positive("tolerance", values["tolerance"]),
        zeta_tolerance=_optional("zeta_tolerance", values["zeta_tolerance"]),
        min_excitation=_optional("min_excitation", values["min_excitation"]),
        max_misfit=_optional("max_misfit", values["max_misfit"]),
    )


# --- public API ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class Estimate:
    """One accepted estimate (eq. 15).

    Attributes
    ----------
    time_s : float
        Time of the accepting sample, from the first sample fed to the estimator.
    sample_index : int
        Index of that sample.
    omega_n_rad_s, sigma, zeta : float
        ``Z_omega_n``, ``Z_sigma`` and ``Z_zeta`` at acceptance (eq. 15).
    operation_time_s : float
        ``n_hat T_s``: window time from its start to acceptance (Sec. II-B).
    convergence_ratio : float
        ``S_omega_n / |Z_omega_n|`` at acceptance (eq. 14).
    misfit : float
        RMS equation error of eq. 9 relative to the RMS of the inertial term ``A beta``.
    excitation : float
        RMS of ``A beta`` relative to the RMS of ``q`` over the window (eq. 6).
    """

    time_s: float
    sample_index: int
    omega_n_rad_s: float
    sigma: float
    zeta: float
    operation_time_s: float
    convergence_ratio: float
    misfit: float
    excitation: float


class RunningValues(NamedTuple):
    """The current window's running values (NaN where not yet defined); read every block, so
    a tuple (a frozen dataclass takes 2-4 us to build)."""

    omega_n_rad_s: float
    sigma: float
    zeta: float
    convergence_ratio: float
    window_time_s: float


class AlgebraicEstimator(RestartBookkeeping):
    """Online algebraic estimator of ``omega_n``, ``sigma`` and ``zeta`` (seed 000, Sec. II).

    Feed it blocks of actuator and sensor samples with :meth:`update`; it returns the estimates
    accepted inside the block. The state carries over between blocks, so the way a record is
    cut into blocks does not change the result.

    Parameters
    ----------
    sample_time_s : float
        Sample time T_s of the data.
    reset_time_s : float
        T_r of Sec. II-B (0.015 s in the paper).
    **settings
        Any key of :func:`make_settings` (``variant``, ``integration``, ...).

    Attributes
    ----------
    settings : AlgebraicSettings
    restarts : int
        Re-initiations so far, whatever their cause (see ``restart_counts``).
    restart_counts : dict
        The same by cause: ``accepted``, ``timeout``, ``unexcited``, ``misfit``,
        ``non_finite``, ``requested``.
    last_reset_reason : str
        Why the estimator last re-initiated other than after an accepted estimate: a timeout
        after T_r, a converged window refused for its excitation or misfit, non-finite input,
        or :meth:`reset`; empty if it never did.
    samples_seen : int
    """

    method = "algebraic"
    CAUSES = _CAUSES

    def __init__(self, sample_time_s: float, *, reset_time_s: float = 0.015, **settings):
        self.sample_time_s = positive("sample_time_s", sample_time_s)
        self.settings = make_settings(reset_time_s=reset_time_s, **settings)
        n_reset = int(round(self.settings.reset_time_s / self.sample_time_s))
        if n_reset < 4:
            raise ValueError(f"reset_time_s={self.settings.reset_time_s!r}: must span at least "
                             f"4 samples of {self.sample_time_s:g} s")
        s = self.settings
        self._weights = np.array([
            s.ewma_weight, s.ewmstd_weight, s.tolerance,
            -1.0 if s.max_misfit is None else s.max_misfit,
            -1.0 if s.zeta_tolerance is None else s.zeta_tolerance,
            -1.0 if s.min_excitation is None else s.min_excitation])
        moving = s.convergence == "moving_window"
        if moving and s.window_samples + 2 > n_reset:
            raise ValueError(f"window_samples={s.window_samples!r}: the moving window must fill "
                             f"within reset_time_s={s.reset_time_s:g} s ({n_reset} samples of "
                             f"{self.sample_time_s:g} s)")
        self._int_settings = np.array([
            n_reset, _INTEGRATION_RULES.index(s.integration), _INPUT_HOLDS.index(s.input_hold),
            s.integration_order, CONVERGENCE_RULES.index(s.convergence), s.window_samples],
            dtype=np.int64)
        self._ring = np.zeros((3, s.window_samples if moving else 1))
        self._state = np.zeros(_N_FLOAT_STATE)
        self._start_bookkeeping()
        self._istate[_N] = -1

    def _describe_restart(self, cause: int, sample: int, t_s: float) -> str:
        if cause == _TIMEOUT:
            return (f"no convergence within reset_time_s={self.settings.reset_time_s:g} s "
                    f"(window ended at sample {sample}, t={t_s:.6f} s)")
        if cause == NON_FINITE:
            return f"non-finite input at sample {sample} (t={t_s:.6f} s)"
        if cause == _UNEXCITED:
            return (f"window converged (eq. 14) with excitation "
                    f"{self._state[_LAST_EXCITATION]:.3g} < min_excitation="
                    f"{self.settings.min_excitation:g}: refused at sample {sample}, t={t_s:.6f} s")
        if cause == _MISFIT:
            return (f"window converged (eq. 14) with misfit {self._state[_LAST_MISFIT]:.3g} > "
                    f"max_misfit={self.settings.max_misfit:g}: refused at sample {sample}, "
                    f"t={t_s:.6f} s")
        return ""

    @property
    def running(self) -> RunningValues:
        """Running ``Z`` values of the current window and ``S_omega_n / |Z_omega_n|``."""
        n = int(self._istate[_N])
        window_time_s = n * self.sample_time_s if n >= 0 else math.nan
        if n < 0 or self._istate[_COUNT] == 0:
            return RunningValues(math.nan, math.nan, math.nan, math.nan, window_time_s)
        st, h = self._state, self.sample_time_s
        z_omega = st[_Z_OMEGA]
        ratio = math.sqrt(st[_S2_OMEGA]) / abs(z_omega) if z_omega != 0.0 else math.inf
        return RunningValues(float(z_omega / h), float(st[_Z_SIGMA] / h), float(st[_Z_ZETA]),
                             float(ratio), window_time_s)

    def reset(self, reason: str = "") -> None:
        """Re-initiate: the next sample opens a new window, as after a gap in the data."""
        self._istate[_N] = -1
        self._istate[_HISTORY] = 0
        self._count_reset(reason)

    def update(self, u, y) -> list[Estimate]:
        """Process one block of actuator ``u`` and sensor ``y`` samples (volts).

        Returns the estimates accepted inside the block, oldest first. A non-finite sample
        re-initiates the estimator; estimation resumes with the next finite sample.
        """
        return self._update(*block_arrays(u, y), _NO_TRACE)

    def _update(self, u, y, trace) -> list[Estimate]:
        out = np.empty((u.shape[0] // 3 + 1, _N_OUT))
        n_out = _estimate_block(u, y, self._weights, self._int_settings, self._state,
                                self._istate, out, self._ring, trace)
        h = self.sample_time_s
        return [Estimate(time_s=float(row[_OUT_SAMPLE] * h), sample_index=int(row[_OUT_SAMPLE]),
                         omega_n_rad_s=float(row[_OUT_OMEGA] / h),
                         sigma=float(row[_OUT_SIGMA] / h), zeta=float(row[_OUT_ZETA]),
                         operation_time_s=float(row[_OUT_N] * h),
                         convergence_ratio=float(row[_OUT_RATIO]), misfit=float(row[_OUT_MISFIT]),
                         excitation=float(row[_OUT_EXCITATION]))
                for row in out[:n_out].tolist()]


_NO_TRACE = np.empty((0, _N_TRACE))


@dataclasses.dataclass(frozen=True)
class ConvergenceTrace:
    """Per-sample view of a record's estimation windows (:func:`convergence_trace`).

    Attributes
    ----------
    time_s : numpy.ndarray
        Sample times from the first sample.
    window_time_s : numpy.ndarray
        ``n T_s`` inside the open window (NaN outside one).
    omega_n_rad_s, sigma, zeta : numpy.ndarray
        The raw estimates of eq. 11 at each sample (NaN while the 3 x 3 system of eq. 10 is
        not solvable).
    centre_omega_n_rad_s : numpy.ndarray
        The criterion's ``Z_omega_n``: the EWMA of eq. 12 or the moving window's mean (NaN
        until the window holds W estimates).
    ratio : numpy.ndarray
        ``S_omega_n / |Z_omega_n|`` of eq. 14 under the chosen criterion (NaN likewise).
    estimates : list of Estimate
        The estimates accepted over the record, as :meth:`AlgebraicEstimator.update` gives
        them.
    """

    time_s: np.ndarray
    window_time_s: np.ndarray
    omega_n_rad_s: np.ndarray
    sigma: np.ndarray
    zeta: np.ndarray
    centre_omega_n_rad_s: np.ndarray
    ratio: np.ndarray
    estimates: list


def convergence_trace(u, y, sample_time_s: float, **settings) -> ConvergenceTrace:
    """One estimator pass over a record that also keeps every sample's running values.

    The same kernel as :meth:`AlgebraicEstimator.update` (so the estimates are identical),
    writing eq. 11's raw estimates and eq. 14's ratio per sample: this is what seed 000,
    Fig. 4 plots. To watch one window run on, give a ``tolerance`` nothing meets and a long
    ``reset_time_s``.
    """
    estimator = AlgebraicEstimator(sample_time_s, **settings)
    u, y = block_arrays(u, y)
    trace = np.empty((u.shape[0], _N_TRACE))
    estimates = estimator._update(u, y, trace)
    h = estimator.sample_time_s
    return ConvergenceTrace(time_s=np.arange(u.shape[0]) * h, window_time_s=trace[:, 0] * h,
                            omega_n_rad_s=trace[:, 1] / h, sigma=trace[:, 2] / h,
                            zeta=trace[:, 3].copy(), centre_omega_n_rad_s=trace[:, 4] / h,
                            ratio=trace[:, 5].copy(), estimates=estimates)


def estimate_parameters(u, y, sample_time_s: float, **settings) -> list[Estimate]:
    """All estimates accepted over a whole record (one :class:`AlgebraicEstimator` pass).

    Parameters
    ----------
    u, y : array_like
        Actuator and sensor samples of equal length.
    sample_time_s : float
    **settings
        ``reset_time_s`` and any key of :func:`make_settings`.
    """
    return AlgebraicEstimator(sample_time_s, **settings).update(u, y)
