"""Algebraic estimator of one lightly damped mode with EWMA/EWMSTD re-initiation (seed 000).

The model is seed 000, eq. 1: ``y'' + 2 zeta omega_n y' + omega_n**2 y = sigma**2 u``. Inside an
estimation window that starts at ``t = 0`` the time-varying filters of eq. 7 turn it into the
linear relation of eq. 6, ``q = A beta + B xi + C eta`` with ``A, B, C`` of eq. 8; the
least-squares integrals of eq. 10 are accumulated from the window start and solved at every
sample, eq. 11 gives ``sigma, zeta, omega_n``, and the EWMA/EWMSTD criterion of eqs. 12-14
decides when the window has converged (eq. 15) or, after ``reset_time_s`` (T_r), that it has
not. The estimator then re-initiates: a new window starts at the current sample.

Readings of the paper settled here
----------------------------------
* Eq. 4 reads ``s**-2 d2U/ds2`` on the left (the printed ``dU/ds`` is a typo); eq. 5 and eq. 7
  are consistent with that reading.
* The filters of eq. 7 are evaluated in closed form. With the running moments
  ``M_p(t) = int_0^t tau**p y dtau`` and ``U_p`` likewise for ``u``, Cauchy's formula for
  repeated integration gives ``q = t U_2 - U_3``, ``beta = 2 t M_0 - 6 M_1 + t**2 y``,
  ``xi = 3 M_2 - 2 t M_1`` and ``eta = t M_2 - M_3``: the same signals as the integrator
  chains of eq. 7 with zero initial states, accumulated recursively sample by sample.
* ``integration_order`` generalises the ``s**-2`` of eq. 4 to ``s**-nu``. The paper's value is
  2; ``nu = 3`` (the default) integrates every term of eq. 6 once more, which lowers the weight
  of the unmodelled higher modes (mode 4 of the X axis is 3.2 times faster than mode 1) in the
  fit and makes windows that start in mid-oscillation converge sooner.
* Integration rule. ``"trapezoidal"`` integrates the moments of ``y`` by the trapezoidal rule;
  its error falls with the square of the sample time and at 30 kHz biases zeta by tens of
  percent. ``"adams_moulton"`` (the default) uses the 3-step Adams-Moulton rule (order 4), from
  samples before the window start where they exist, starting with the trapezoidal and 2-step
  rules after a gap in the data.
* Input hold. The rig drives the stage through a zero-order hold, so ``"zero_order"`` (the
  default) integrates the moments of ``u`` exactly for a piecewise-constant input;
  ``"linear"`` applies the trapezoidal rule to the samples of ``u``, which delays the input by
  half a sample against the output.
* The integrals of eq. 10 use the trapezoidal rule in every variant. Their rule only weights
  the equation error over the window; it does not bias the solution when eq. 6 holds.
* Time is measured in samples inside the filters and the fit (``A`` then carries a factor
  ``1 / T_s**2`` and ``B`` a factor ``1 / T_s``), which keeps the 3 x 3 system well scaled.
* Eq. 11 is evaluated with the signed square root ``r(x) = sign(x) sqrt(|x|)``:
  ``sigma = 1 / r(A)``, ``omega_n = r(C / A)``, ``zeta = B / (2 r(A C))``. Where the
  least-squares solution is non-physical (``A <= 0`` or ``C / A <= 0``) the EWMAs of eq. 12 then
  see negative values instead of complex ones, so that the conditions ``Z_sigma > 0`` and
  ``Z_zeta > 0`` of eq. 14 carry meaning; eq. 14 also requires ``Z_omega_n > 0``, which the
  printed ``omega_n = sqrt(C / A)`` takes for granted.
* The EWMAs start (``i = 1``) at the first sample of a window whose 3 x 3 system is solvable
  (the third sample after the window start). They are initialised as printed,
  ``Z(1) = X(1)`` and ``S(1) = X(1)``; eq. 13 uses ``Z(i)`` of the same sample. With
  ``S(1) = X(1)`` the ratio ``S / |Z|`` cannot fall faster than ``(1 - lambda_2)**((i - 1)/2)``,
  so ``ewmstd_weight`` and ``tolerance`` set a minimum operation time.
* The operation time is the window time ``n T_s`` of the accepting sample (``n = 0`` at the
  window start); ``time_s`` counts from the first sample fed to the estimator.

Departures from the paper (``variant="refined"``, the default)
-----------------------------------------------------------------
* Integration order 3, the Adams-Moulton rule and the zero-order input hold (above).
* A converged window must contain the resonance and be explained by it. When eq. 14 holds,
  two ratios of the fitted eq. 6 are checked and the window is refused (the estimator
  re-initiates at once) if either fails:

  - ``excitation``: RMS of the inertial term ``A beta`` over RMS of the input term ``q``, at
    least ``min_excitation``. A constant or ramp in ``y`` contributes nothing to ``beta``; a
    window that sees only a static response and a trace of a fast mode (noiseless data long
    after a step, where mode 4 alone still rings and fits eq. 1 exactly) has a ratio near
    1e-7, a window with mode-1 ringing on a 35 Hz triangle one above 3e-3.
  - ``misfit``: RMS equation error of eq. 9 at the solution over RMS of ``A beta``, at most
    ``max_misfit``. On the X axis after a step this refuses every window from about 35 ms on,
    when the mode-1 ringing has decayed and mode 4 (barely damped, and weighted by
    ``omega**2`` in ``beta``) and the noise carry a large share of the inertial term.

  Without them the estimator "converges" on mode 4 or on noise when nothing excites the
  resonance. Refusing at once, rather than letting the window run on, matters: a long window
  dilutes its error below any threshold and then passes with a biased estimate.
* ``zeta_tolerance``: eq. 14 also requires ``S_zeta / Z_zeta`` (eqs. 12-13 on zeta) to be
  small. A window whose omega_n has settled while zeta still swings is still being pulled by
  the higher modes; this removes most estimates off by more than 1 % on a triangle.
* Criterion constants ``lambda_1 = 0.2``, ``lambda_2 = 0.35``, ``delta = 2e-3``. While the
  running estimate drifts by ``r`` per sample, ``Z`` lags it by ``r (1 - lambda_1) / lambda_1``,
  so eq. 14 admits a drift of up to ``delta lambda_1 / (1 - lambda_1)`` per sample (0.05 %,
  1.5 % per ms, here); a larger ``lambda_1`` lets windows pass at a turning point of the slow
  swing the higher modes impose on the estimate (on a noiseless triangle, omega_n off by up to
  3.7 % with ``lambda_1 = 0.3``). The floor of ``S(1) = X(1)`` is the 30th EWMA update, 32
  samples or 1.07 ms at 30 kHz (one period of the 716 Hz mode is 1.40 ms).

``variant="paper"`` selects the method as printed: order 2, trapezoidal rule, linear input, no
zeta, excitation or misfit check, and ``lambda_1 = lambda_2 = 0.5``, ``delta = 1e-3``. The
paper does not print its constants; these put the floor of ``S(1) = X(1)`` at the 21st EWMA
update, the 21 samples of the 1.05 ms minimum in its Table II at a 50 us sample time. Every
setting can be overridden on its own, so each departure can be measured separately.

The moving-window criterion (``convergence="moving_window"``)
--------------------------------------------------------------
Seed 000 compares eq. 14 (Fig. 4) with the criterion of its ref. [17], which it calls the most
efficient of the earlier ones. Read here as: eq. 14 with ``Z`` the mean and ``S`` the population
standard deviation (``ddof = 0``) of the last ``W = window_samples`` raw estimates of eq. 11,
held per parameter in a circular buffer (slot ``(i - 1) mod W`` for the i-th estimate of the
window) and computed two-pass; tested only once the buffer is full (``i >= W``); an accepted
window reports the buffer means (eq. 15). The zeta check uses the same window on zeta; the
filters, least squares and refusal checks are shared, so both criteria see the same estimates.
The EWMA keeps 2 numbers per parameter, the window 3 W in all: the paper's "less memory".

``variant="fast"`` is the refined method with this criterion, ``W = 11``, ``delta = 3.5e-3``
and no zeta tolerance: the most accurate setting of the sweep in
``scripts/reproduce_seed000_pareto.py`` whose mean operation time on the 60 dB step is within
one period of the 716 Hz mode (docs/algebraic_estimator.md gives its figures and its price:
zeta and the triangle's worst case are several times worse than the default's).
"""
from __future__ import annotations

import dataclasses
import math

import numba
import numpy as np

__all__ = ["AlgebraicSettings", "AlgebraicEstimator", "ConvergenceTrace", "Estimate",
           "RunningValues", "convergence_trace", "estimate_parameters", "make_settings",
           "VARIANTS", "MAX_WINDOW_SAMPLES"]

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

# Integer state layout.
_N = 0               # sample index inside the window (-1: no window, the next sample opens one)
_HISTORY = 1         # number of valid previous samples (0..3)
_COUNT = 2           # number of EWMA updates in this window (i of eq. 12)
_INVALID = 3         # 1 while the input is non-finite
_SAMPLE = 4          # index of the next sample since the start of the data
_LAST_CAUSE = 5      # cause of the last re-initiation other than an accepted estimate
_LAST_SAMPLE = 6     # sample index of that re-initiation
_COUNTS = 7          # re-initiations by cause (one slot per cause)
_N_INT_STATE = 13

# Causes of a re-initiation (indices into the counts).
_ACCEPTED, _TIMEOUT, _UNEXCITED, _MISFIT, _NON_FINITE, _REQUESTED = range(6)
_CAUSE_NAMES = ("accepted", "timeout", "unexcited", "misfit", "non_finite", "requested")

# Columns of an accepted estimate in the kernel's output.
(_OUT_SAMPLE, _OUT_OMEGA, _OUT_SIGMA, _OUT_ZETA, _OUT_N, _OUT_RATIO, _OUT_MISFIT,
 _OUT_EXCITATION) = range(8)
_N_OUT = 8
_N_TRACE = 6         # columns of the per-sample trace (see _estimate_block)


@numba.njit(cache=True, nogil=True, error_model="numpy")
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


@numba.njit(cache=True, nogil=True, error_model="numpy")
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


@numba.njit(cache=True, nogil=True, error_model="numpy")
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


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _signed_root(x):
    return math.copysign(math.sqrt(abs(x)), x)


@numba.njit(cache=True, nogil=True, error_model="numpy")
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


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _open_window(state, istate):
    for j in range(_WINDOW_FIRST, _WINDOW_LAST):
        state[j] = 0.0
    istate[_N] = 0
    istate[_COUNT] = 0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _reinitiate(state, istate, cause, sample):
    istate[_LAST_CAUSE] = cause
    istate[_LAST_SAMPLE] = sample
    istate[_COUNTS + cause] += 1
    _open_window(state, istate)


@numba.njit(cache=True, nogil=True, error_model="numpy")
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
        sample = istate[_SAMPLE]
        istate[_SAMPLE] = sample + 1
        if not (math.isfinite(uk) and math.isfinite(yk)):
            if istate[_INVALID] == 0:
                istate[_INVALID] = 1
                istate[_HISTORY] = 0
                _reinitiate(state, istate, _NON_FINITE, sample)
                istate[_N] = -1
            continue
        istate[_INVALID] = 0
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
                    istate[_COUNTS + _ACCEPTED] += 1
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
_CONVERGENCE_RULES = ("ewma", "moving_window")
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


def _number(key, value, *, upper=None, optional=False):
    if value is None and optional:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{key}={value!r}: must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{key}={value!r}: must be finite")
    if value <= 0.0:
        raise ValueError(f"{key}={value!r}: must be > 0")
    if upper is not None and value > upper:
        raise ValueError(f"{key}={value!r}: must be <= {upper:g}")
    return value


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
        period (see the module docstring).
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
        reset_time_s=_number("reset_time_s", reset_time_s),
        integration=_choice("integration", values["integration"], _INTEGRATION_RULES),
        input_hold=_choice("input_hold", values["input_hold"], _INPUT_HOLDS),
        integration_order=int(order),
        convergence=_choice("convergence", values["convergence"], _CONVERGENCE_RULES),
        window_samples=int(width),
        ewma_weight=_number("ewma_weight", values["ewma_weight"], upper=1.0),
        ewmstd_weight=_number("ewmstd_weight", values["ewmstd_weight"], upper=1.0),
        tolerance=_number("tolerance", values["tolerance"]),
        zeta_tolerance=_number("zeta_tolerance", values["zeta_tolerance"], optional=True),
        min_excitation=_number("min_excitation", values["min_excitation"], optional=True),
        max_misfit=_number("max_misfit", values["max_misfit"], optional=True),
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


@dataclasses.dataclass(frozen=True)
class RunningValues:
    """The current window's running values (NaN where not yet defined)."""

    omega_n_rad_s: float
    sigma: float
    zeta: float
    convergence_ratio: float
    window_time_s: float


class AlgebraicEstimator:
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
    last_reset_reason : str
        Why the estimator last re-initiated other than after an accepted estimate: a timeout
        after T_r, a converged window refused for its misfit, non-finite input, or
        :meth:`reset`; empty if it never did.
    """

    def __init__(self, sample_time_s: float, *, reset_time_s: float = 0.015, **settings):
        self.sample_time_s = _number("sample_time_s", sample_time_s)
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
            s.integration_order, _CONVERGENCE_RULES.index(s.convergence), s.window_samples],
            dtype=np.int64)
        self._ring = np.zeros((3, s.window_samples if moving else 1))
        self._state = np.zeros(_N_FLOAT_STATE)
        self._istate = np.zeros(_N_INT_STATE, dtype=np.int64)
        self._istate[_N] = -1
        self._istate[_LAST_CAUSE] = -1
        self._reset_reason = ""

    @property
    def restarts(self) -> int:
        return int(self._istate[_COUNTS:_COUNTS + len(_CAUSE_NAMES)].sum())

    @property
    def restart_counts(self) -> dict[str, int]:
        """Re-initiations by cause (``accepted``, ``timeout``, ``unexcited``, ``misfit``,
        ``non_finite``, ``requested``)."""
        return {name: int(self._istate[_COUNTS + i]) for i, name in enumerate(_CAUSE_NAMES)}

    @property
    def samples_seen(self) -> int:
        return int(self._istate[_SAMPLE])

    @property
    def last_reset_reason(self) -> str:
        cause = int(self._istate[_LAST_CAUSE])
        sample = int(self._istate[_LAST_SAMPLE])
        t_s = sample * self.sample_time_s
        if cause == _TIMEOUT:
            return (f"no convergence within reset_time_s={self.settings.reset_time_s:g} s "
                    f"(window ended at sample {sample}, t={t_s:.6f} s)")
        if cause == _NON_FINITE:
            return f"non-finite input at sample {sample} (t={t_s:.6f} s)"
        if cause == _UNEXCITED:
            return (f"window converged (eq. 14) with excitation "
                    f"{self._state[_LAST_EXCITATION]:.3g} < min_excitation="
                    f"{self.settings.min_excitation:g}: refused at sample {sample}, t={t_s:.6f} s")
        if cause == _MISFIT:
            return (f"window converged (eq. 14) with misfit {self._state[_LAST_MISFIT]:.3g} > "
                    f"max_misfit={self.settings.max_misfit:g}: refused at sample {sample}, "
                    f"t={t_s:.6f} s")
        if cause == _REQUESTED:
            return self._reset_reason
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
        self._istate[_INVALID] = 0
        self._istate[_LAST_CAUSE] = _REQUESTED
        self._istate[_LAST_SAMPLE] = self._istate[_SAMPLE]
        self._istate[_COUNTS + _REQUESTED] += 1
        self._reset_reason = reason or "reset requested"

    def update(self, u, y) -> list[Estimate]:
        """Process one block of actuator ``u`` and sensor ``y`` samples (volts).

        Returns the estimates accepted inside the block, oldest first. A non-finite sample
        re-initiates the estimator; estimation resumes with the next finite sample.
        """
        u = np.ascontiguousarray(u, dtype=np.float64)
        y = np.ascontiguousarray(y, dtype=np.float64)
        if u.ndim != 1 or y.ndim != 1 or u.shape != y.shape:
            raise ValueError(f"u and y must be 1-D arrays of equal length, got shapes "
                             f"{u.shape} and {y.shape}")
        return self._update(u, y, _NO_TRACE)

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
    u = np.ascontiguousarray(u, dtype=np.float64)
    y = np.ascontiguousarray(y, dtype=np.float64)
    if u.ndim != 1 or y.ndim != 1 or u.shape != y.shape:
        raise ValueError(f"u and y must be 1-D arrays of equal length, got shapes "
                         f"{u.shape} and {y.shape}")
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
