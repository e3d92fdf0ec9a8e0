"""Recursive-least-squares resonance trackers (seed 001, Secs. 3 and 5.1) and a better-conditioned
one of our own.

Seed 001 fits the ARX form of the bilinear-discretised second-order stage (eq. 12),
``y(k) + a1 y(k-1) + a2 y(k-2) = b0 u(k) + b1 u(k-1) + b2 u(k-2)``, with
``x(k) = [-y(k-1), -y(k-2), u(k), u(k-1), u(k-2)]`` and ``theta = [a1, a2, b0, b1, b2]``, by
eq. 5 with the a-priori error ``e(k) = d(k) - theta(k-1)^T x(k)``:

* ``rls`` (``RlsTracker``): recursive least squares, eq. 5 with ``lambda = 1``;
* ``ff_rls`` (``FfRlsTracker``): FF-RLS, eq. 5 with a constant forgetting factor;
* ``vff_rls`` (``VffRlsTracker``): VFF-RLS, eq. 5 with ``lambda(k) = f_0 - f_a arctan(g E_m(k))``
  (eq. 10, ``f_a = (1 - lambda_min) / pi``, ``f_0 = (1 + lambda_min) / 2``), driven by
  ``E_m(k) = |e(k)| - L(k - 1)`` (eq. 9) with ``L(k)`` the running mean of ``|e|`` (eq. 8).

The resonance comes from eq. 12 inverted: ``omega**2 = t_a**2 (1 + a1 + a2) / (1 - a1 + a2)``,
``zeta = t_a (1 - a2) / (omega (1 - a1 + a2))``, ``sigma**2 = omega**2 B(1) / A(1)``.

* ``delta_rls`` (``DeltaRlsTracker``, ours): the same recursion on a prefiltered
  delta-operator model. ``u`` and ``y`` pass one Butterworth low-pass; with
  ``delta = (q - 1) / T`` and time in units of ``1 / omega_ref``,
  ``delta**2 y(k-2) + alpha_1 delta y(k-2) + alpha_0 y(k-2) = beta_0 u(k-2) + beta_1 delta u(k-2)``
  (the rig's exact zero-order-hold model), whose poles map back exactly (``z = 1 + h mu``,
  ``s = ln(z) / T``). Its forgetting factor is ``1 - T_s / T_0`` (eq. 7) with the memory
  ``T_0`` cut short while the short-term mean square of ``e`` exceeds ``detection_ratio``
  times its long-term one.

An estimate is accepted at the end of a check window in which the running estimate stayed in
range, an input was present and ``omega_n`` settled (for VFF also: the window's mean
``lambda`` above ``(1 + lambda_min) / 2``, Sec. 4, item 2). The readings of the paper settled
here, the additions (covariance cap, acceptance, non-finite samples), why the ARX fit fails at
realistic SNR and the delta tracker's design and measured figures: docs/rls.md.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import signal

from nanopos_common.checks import positive

from .algebraic import RunningValues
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

__all__ = ["TRACKER_METHODS", "RlsSettings", "RlsEstimate", "ResonanceTrack", "RlsTracker",
           "FfRlsTracker", "VffRlsTracker", "DeltaRlsTracker", "make_settings",
           "track_resonance", "arx_to_modal", "delta_to_modal"]

# --- per-sample kernel --------------------------------------------------------------------
_ARX, _DELTA = 0, 1                       # model kinds
_NO_FORGETTING, _CONSTANT, _VARIABLE, _DETECTING = 0, 1, 2, 3

# Float settings.
_F_LAMBDA = 0          # constant forgetting factor (1 for plain RLS)
_F_LAMBDA_MIN = 1      # lambda_min of eq. 10
_F_RATE_GAIN = 2       # g of eq. 10
_F_TOLERANCE = 3
_F_MIN_EXCITATION = 4  # negative: check off
_F_OMEGA_MIN = 5       # rad/s
_F_OMEGA_MAX = 6
_F_STEP = 7            # ARX: T_s; delta: T_s omega_ref (the normalised step h)
_F_OMEGA_REF = 8       # delta: omega_ref
_F_P0 = 9
_F_WINDOW_WEIGHT = 10  # 1 / window samples, weight of the window's running mean squares
_F_ACCEPT_LAMBDA = 11  # VFF: mean lambda of an accepted window must exceed this; else -1
_F_FAST_LAMBDA = 12    # delta: forgetting factor while a change is detected
_F_DETECTION_RATIO = 13
_F_SHORT_WEIGHT = 14   # delta: weights of the short- and long-term mean squares of e
_F_LONG_WEIGHT = 15
_N_F_SETTINGS = 16

# Integer settings.
_I_KIND = 0
_I_FORGETTING = 1
_I_WINDOW = 2          # check window, samples
_I_HOLDOFF = 3         # finite samples after a (re)start before the fit resumes
_I_N_SOS = 4           # prefilter sections (0: none)
_N_I_SETTINGS = 5

# Float state.
_Y1, _Y2, _U1, _U2 = 0, 1, 2, 3   # (filtered) samples k-1 and k-2
_ERROR_LEVEL = 4       # VFF: L(k) of eq. 8 (mean |e|); delta: long-term mean square of e
_LAMBDA = 5            # forgetting factor of the last update
_MS_U = 6              # running mean squares over about one window
_MS_Y = 7
_MS_E = 8
_MS_D = 9
_W_MIN = 10            # omega_n range and lambda sum of the open window
_W_MAX = 11
_W_LAMBDA = 12
_OMEGA = 13            # running estimate (NaN where the model is no damped mode)
_ZETA = 14
_SIGMA = 15
_MS_E_SHORT = 16       # delta: short-term mean square of e
_N_F_STATE = 17

# The tracker's own slots of the integer state (the others: bookkeeping.py).
_N_UPDATES = 0         # k of eq. 8 (updates since the last re-initialisation)
_VALID = 1             # consecutive finite samples since the last (re)start
_WINDOW_N = 2          # samples in the open check window (0: none open)

# Its own causes of a window closure (or re-initialisation).
_UNSETTLED, _UNEXCITED, _OUT_OF_RANGE = OWN_CAUSES
_CAUSES = cause_table("unsettled", "unexcited", "out_of_range")

# Columns of an accepted estimate and of the per-sample track.
(_OUT_SAMPLE, _OUT_OMEGA, _OUT_SIGMA, _OUT_ZETA, _OUT_SPREAD, _OUT_MISFIT, _OUT_EXCITATION,
 _OUT_LAMBDA) = range(8)
_N_OUT = 8
_TRACK_OMEGA, _TRACK_ZETA, _TRACK_SIGMA, _TRACK_LAMBDA = range(4)
_N_TRACK = 4


@kernel
def _bilinear_modal(a1, a2, b_sum, ta):
    """``(omega_n, zeta, sigma)`` from eq. 12 inverted; NaN where no real ``omega_n`` fits."""
    num = 1.0 + a1 + a2
    den = 1.0 - a1 + a2
    nan = math.nan
    if not (den != 0.0 and num / den > 0.0):
        return nan, nan, nan
    omega = ta * math.sqrt(num / den)
    zeta = ta * (1.0 - a2) / (omega * den)
    gain = b_sum / num
    sigma = omega * math.sqrt(gain) if gain > 0.0 else nan
    return omega, zeta, sigma


@kernel
def _delta_modal(alpha_1, alpha_0, beta_0, h):
    """``(omega_n, zeta, sigma)`` in units of ``omega_ref`` from the delta model, exact for a
    zero-order hold: ``z = 1 + h mu`` for the roots ``mu`` of ``mu**2 + alpha_1 mu + alpha_0``,
    ``s = ln(z) / h``; NaN unless the poles are complex."""
    nan = math.nan
    disc = 4.0 * alpha_0 - alpha_1 * alpha_1
    if not disc > 0.0:
        return nan, nan, nan
    re = 1.0 - 0.5 * h * alpha_1
    im = 0.5 * h * math.sqrt(disc)
    # ln|z| from |z|**2 = 1 - h alpha_1 + h**2 alpha_0, without losing the small part
    log_radius = 0.5 * math.log1p(h * h * alpha_0 - h * alpha_1)
    angle = math.atan2(im, re)
    omega = math.sqrt(log_radius * log_radius + angle * angle) / h
    zeta = -log_radius / (h * omega)
    gain = beta_0 / alpha_0
    sigma = omega * math.sqrt(gain) if gain > 0.0 else nan
    return omega, zeta, sigma


@kernel
def _sos_step(sos, z, x):
    """One sample through second-order sections (transposed direct form II), in place."""
    for i in range(sos.shape[0]):
        y = sos[i, 0] * x + z[i, 0]
        z[i, 0] = sos[i, 1] * x - sos[i, 4] * y + z[i, 1]
        z[i, 1] = sos[i, 2] * x - sos[i, 5] * y
        x = y
    return x


@kernel
def _sos_hold(sos, z, x):
    """Set the section states to the steady state of a constant input ``x``."""
    for i in range(sos.shape[0]):
        y = x * (sos[i, 0] + sos[i, 1] + sos[i, 2]) / (1.0 + sos[i, 4] + sos[i, 5])
        z[i, 1] = sos[i, 2] * x - sos[i, 5] * y
        z[i, 0] = y - sos[i, 0] * x
        x = y


@kernel
def _reinitialise(theta, p, p0, fstate, istate):
    """``theta(0) = 0``, ``P(0) = p0 I``, ``lambda(0) = 1``, ``L(0) = 0`` (Algorithm 1)."""
    n = theta.shape[0]
    for i in range(n):
        theta[i] = 0.0
        for j in range(n):
            p[i, j] = p0 if i == j else 0.0
    fstate[_ERROR_LEVEL] = 0.0
    fstate[_MS_E_SHORT] = 0.0
    fstate[_LAMBDA] = 1.0
    fstate[_OMEGA] = math.nan
    fstate[_ZETA] = math.nan
    fstate[_SIGMA] = math.nan
    istate[_N_UPDATES] = 0
    istate[_VALID] = 0
    istate[_WINDOW_N] = 0


@kernel
def _close_window(istate, cause, sample):
    count_restart(istate, cause, sample)
    istate[_WINDOW_N] = 0


@kernel
def _prior_error(theta, x, d):
    """The a-priori error ``e(k) = d(k) - theta(k-1)^T x(k)``."""
    e = d
    for i in range(theta.shape[0]):
        e -= theta[i] * x[i]
    return e


@kernel
def _rls_update(theta, p, x, e, lam, p_cap, px):
    """Eq. 5 in symmetric form for the a-priori error ``e`` (``px`` is scratch space). The
    division of ``P`` by ``lambda`` is skipped while it would take ``trace P`` above
    ``p_cap``."""
    n = theta.shape[0]
    den = lam
    for i in range(n):
        acc = 0.0
        for j in range(n):
            acc += p[i, j] * x[j]
        px[i] = acc
        den += x[i] * acc
    trace = 0.0
    for i in range(n):
        theta[i] += px[i] * e / den
        for j in range(n):
            p[i, j] -= px[i] * px[j] / den
        trace += p[i, i]
    if trace <= lam * p_cap:
        for i in range(n):
            for j in range(n):
                p[i, j] /= lam


@kernel
def _finite_fit(theta, p):
    total = 0.0
    for i in range(theta.shape[0]):
        total += theta[i]
        for j in range(theta.shape[0]):
            total += p[i, j]
    return math.isfinite(total)


@kernel
def _track_block(u, y, fs, ints, sos, zu, zy, theta, p, fstate, istate, out, track):
    """Run the tracker over one block, updating the state in place.

    Accepted estimates go to the rows of ``out`` (returns their number); if ``track`` has a row
    per sample, the running ``omega_n, zeta, sigma, lambda`` of every sample go there.
    """
    kind, forgetting = ints[_I_KIND], ints[_I_FORGETTING]
    n_window, holdoff = ints[_I_WINDOW], ints[_I_HOLDOFF]
    has_sos = ints[_I_N_SOS] > 0
    h, p0 = fs[_F_STEP], fs[_F_P0]
    p_cap = p0 * theta.shape[0]
    lam_min, gain_g = fs[_F_LAMBDA_MIN], fs[_F_RATE_GAIN]
    f_a = (1.0 - lam_min) / math.pi
    f_0 = 0.5 * (1.0 + lam_min)
    w = fs[_F_WINDOW_WEIGHT]
    keep_track = track.shape[0] == u.shape[0]
    x = np.empty(theta.shape[0])
    px = np.empty(theta.shape[0])
    n_out = 0
    for k in range(u.shape[0]):
        uk, yk = u[k], y[k]
        sample = next_sample(istate)
        if not (math.isfinite(uk) and math.isfinite(yk)):
            if starts_invalid_run(istate):
                _close_window(istate, NON_FINITE, sample)
            istate[_VALID] = 0
        else:
            istate[INVALID] = 0
            if has_sos:
                if istate[_VALID] == 0:
                    _sos_hold(sos, zu, uk)
                    _sos_hold(sos, zy, yk)
                uk = _sos_step(sos, zu, uk)
                yk = _sos_step(sos, zy, yk)
            istate[_VALID] += 1
            if istate[_VALID] > holdoff:
                y1, y2, u1, u2 = fstate[_Y1], fstate[_Y2], fstate[_U1], fstate[_U2]
                if kind == _ARX:
                    x[0], x[1], x[2], x[3], x[4] = -y1, -y2, uk, u1, u2
                    d = yk
                else:
                    x[0] = -(y1 - y2) / h
                    x[1] = -y2
                    x[2] = u2
                    x[3] = (u1 - u2) / h
                    d = (yk - 2.0 * y1 + y2) / (h * h)
                e = _prior_error(theta, x, d)
                if forgetting == _VARIABLE:
                    e_m = abs(e) - fstate[_ERROR_LEVEL]                              # eq. 9
                    lam = f_0 - f_a * math.atan(gain_g * e_m)                      # eq. 10
                    fstate[_ERROR_LEVEL] += ((abs(e) - fstate[_ERROR_LEVEL])
                                             / (istate[_N_UPDATES] + 1))             # eq. 8
                elif forgetting == _DETECTING:
                    fstate[_MS_E_SHORT] += fs[_F_SHORT_WEIGHT] * (e * e - fstate[_MS_E_SHORT])
                    changed = not (fstate[_MS_E_SHORT]
                                   <= fs[_F_DETECTION_RATIO] * fstate[_ERROR_LEVEL])
                    lam = fs[_F_FAST_LAMBDA] if changed else fs[_F_LAMBDA]
                    fstate[_ERROR_LEVEL] += fs[_F_LONG_WEIGHT] * (e * e - fstate[_ERROR_LEVEL])
                elif forgetting == _CONSTANT:
                    lam = fs[_F_LAMBDA]
                else:
                    lam = 1.0
                _rls_update(theta, p, x, e, lam, p_cap, px)
                istate[_N_UPDATES] += 1
                fstate[_LAMBDA] = lam
                if not _finite_fit(theta, p):
                    _reinitialise(theta, p, p0, fstate, istate)
                    _close_window(istate, NON_FINITE, sample)
                else:
                    if kind == _ARX:
                        omega, zeta, sigma = _bilinear_modal(theta[0], theta[1],
                                                             theta[2] + theta[3] + theta[4],
                                                             2.0 / h)
                    else:
                        omega, zeta, sigma = _delta_modal(theta[0], theta[1], theta[2], h)
                        omega *= fs[_F_OMEGA_REF]
                        sigma *= fs[_F_OMEGA_REF]
                    fstate[_OMEGA], fstate[_ZETA], fstate[_SIGMA] = omega, zeta, sigma
                    fstate[_MS_U] += w * (uk * uk - fstate[_MS_U])
                    fstate[_MS_Y] += w * (yk * yk - fstate[_MS_Y])
                    fstate[_MS_E] += w * (e * e - fstate[_MS_E])
                    fstate[_MS_D] += w * (d * d - fstate[_MS_D])
                    if not math.isfinite(omega):
                        omega = -math.inf          # marks the window out of range
                    n_w = istate[_WINDOW_N]
                    if n_w == 0:
                        fstate[_W_MIN] = omega
                        fstate[_W_MAX] = omega
                        fstate[_W_LAMBDA] = 0.0
                    fstate[_W_MIN] = min(fstate[_W_MIN], omega)
                    fstate[_W_MAX] = max(fstate[_W_MAX], omega)
                    fstate[_W_LAMBDA] += lam
                    n_w += 1
                    istate[_WINDOW_N] = n_w
                    if n_w >= n_window:
                        spread = (fstate[_W_MAX] - fstate[_W_MIN]) / omega
                        excitation = math.sqrt(fstate[_MS_U] / fstate[_MS_Y])
                        mean_lam = fstate[_W_LAMBDA] / n_w
                        if not (fstate[_W_MIN] >= fs[_F_OMEGA_MIN]
                                and fstate[_W_MAX] <= fs[_F_OMEGA_MAX]
                                and 0.0 < zeta < 1.0 and sigma > 0.0 and math.isfinite(sigma)):
                            _close_window(istate, _OUT_OF_RANGE, sample)
                        elif not excitation >= fs[_F_MIN_EXCITATION]:
                            _close_window(istate, _UNEXCITED, sample)
                        elif not (spread <= fs[_F_TOLERANCE]
                                  and mean_lam > fs[_F_ACCEPT_LAMBDA]):
                            _close_window(istate, _UNSETTLED, sample)
                        else:
                            out[n_out, _OUT_SAMPLE] = sample
                            out[n_out, _OUT_OMEGA] = omega
                            out[n_out, _OUT_SIGMA] = sigma
                            out[n_out, _OUT_ZETA] = zeta
                            out[n_out, _OUT_SPREAD] = spread
                            out[n_out, _OUT_MISFIT] = math.sqrt(fstate[_MS_E] / fstate[_MS_D])
                            out[n_out, _OUT_EXCITATION] = excitation
                            out[n_out, _OUT_LAMBDA] = mean_lam
                            n_out += 1
                            _close_window(istate, ACCEPTED, sample)
            fstate[_Y2], fstate[_Y1] = fstate[_Y1], yk
            fstate[_U2], fstate[_U1] = fstate[_U1], uk
        if keep_track:
            track[k, _TRACK_OMEGA] = fstate[_OMEGA]
            track[k, _TRACK_ZETA] = fstate[_ZETA]
            track[k, _TRACK_SIGMA] = fstate[_SIGMA]
            track[k, _TRACK_LAMBDA] = fstate[_LAMBDA]
    return n_out


# --- settings -----------------------------------------------------------------------------
_COMMON = dict(initial_covariance=1e6, check_window_s=0.005, tolerance=0.01,
               min_excitation=1e-3, min_frequency_hz=1.0, max_frequency_hz=None)
_DEFAULTS = {
    "rls": dict(_COMMON),
    "ff_rls": dict(_COMMON, forgetting_factor=0.995),
    "vff_rls": dict(_COMMON, min_forgetting_factor=0.99, rate_gain=1e4),
    "delta_rls": dict(_COMMON, memory_time_s=0.05, fast_memory_time_s=0.001,
                      detection_ratio=10.0, prefilter_cutoff_hz=100.0, prefilter_order=4),
}
TRACKER_METHODS = tuple(_DEFAULTS)
"""The trackers' names (``methods.py``), as the estimator node's ``method`` parameter has them."""

def _tracker_name(method: str) -> str:
    """``method`` as one of ``TRACKER_METHODS``, or a one-line ``ValueError`` naming it."""
    name = method if isinstance(method, str) else None
    if name not in _DEFAULTS:
        raise ValueError(f"method={method!r}: must be one of "
                         f"{', '.join(map(repr, TRACKER_METHODS))}")
    return name


@dataclasses.dataclass(frozen=True)
class RlsSettings:
    """Validated settings of one tracker (see :func:`make_settings`); keys that do not apply to
    ``method`` are None."""

    method: str
    initial_covariance: float
    check_window_s: float
    tolerance: float
    min_excitation: float | None
    min_frequency_hz: float
    max_frequency_hz: float
    forgetting_factor: float | None = None
    min_forgetting_factor: float | None = None
    rate_gain: float | None = None
    memory_time_s: float | None = None
    fast_memory_time_s: float | None = None
    detection_ratio: float | None = None
    prefilter_cutoff_hz: float | None = None
    prefilter_order: int | None = None


def _within(key, value, *, low=0.0, high=math.inf, low_open=True, high_open=False):
    """A finite number > 0 (``checks.positive``) inside the setting's own bounds."""
    number = positive(key, value)
    if number < low or (low_open and number == low):
        raise ValueError(f"{key} must be {'>' if low_open else '>='} {low:g}, got {value!r}")
    if number > high or (high_open and number == high):
        raise ValueError(f"{key} must be {'<' if high_open else '<='} {high:g}, got {value!r}")
    return number


def make_settings(method: str, sample_time_s: float, /, **overrides) -> RlsSettings:
    """Validated settings of ``method`` at ``sample_time_s``: its defaults, any overridden.

    Parameters
    ----------
    method : {"rls", "ff_rls", "vff_rls", "delta_rls"}
    sample_time_s : float
        T_s of the data (bounds ``max_frequency_hz``, ``prefilter_cutoff_hz``, the windows).
    initial_covariance : float
        ``P(0) = initial_covariance I`` (Algorithm 1, read as ``I / sigma``); also sets the cap
        ``n initial_covariance`` of ``trace P``.
    check_window_s : float
        Length of a check window (acceptance, see the module notes); at least 2 samples.
    tolerance : float
        Largest spread of ``omega_n`` over a window, relative to its final value.
    min_excitation : float or None
        Smallest RMS ratio of the regression's ``u`` to its ``y`` over a window; None: off.
    min_frequency_hz, max_frequency_hz : float
        Range of an accepted ``omega_n / 2 pi``; ``max_frequency_hz=None`` is a quarter of the
        sample rate.
    forgetting_factor : float
        ``ff_rls``: the constant ``lambda`` of eq. 5, in (0, 1] (default 0.995,
        ``(1 + lambda_min) / 2`` for the VFF default ``lambda_min = 0.99``).
    min_forgetting_factor, rate_gain : float
        ``vff_rls``: ``lambda_min`` in (0, 1) and ``g`` (1/V) of eq. 10.
    memory_time_s, fast_memory_time_s : float
        ``delta_rls``: ``T_0`` of eq. 7 (``lambda = 1 - T_s / T_0``) while the model explains the
        data, and while a change is detected; both above ``T_s``.
    detection_ratio : float
        ``delta_rls``: a change is detected while the short-term mean square of the a-priori
        error exceeds this many times its long-term mean square (above 1).
    prefilter_cutoff_hz, prefilter_order : float, int
        ``delta_rls``: the Butterworth low-pass applied to ``u`` and ``y`` (order 1-8), below the
        Nyquist frequency.

    Raises
    ------
    ValueError
        On an unknown method or key (named) or an invalid value (key and value named).
    """
    method = _tracker_name(method)
    t_s = positive("sample_time_s", sample_time_s)
    values = dict(_DEFAULTS[method])
    for key, value in overrides.items():
        if key not in values:
            raise ValueError(f"unknown setting {key!r} for method {method!r} "
                             f"(known: {', '.join(values)})")
        values[key] = value
    nyquist_hz = 0.5 / t_s
    checked = dict(
        initial_covariance=positive("initial_covariance", values["initial_covariance"]),
        check_window_s=_within("check_window_s", values["check_window_s"], low=2.0 * t_s,
                               low_open=False),
        tolerance=positive("tolerance", values["tolerance"]),
        min_excitation=(None if values["min_excitation"] is None else
                        positive("min_excitation", values["min_excitation"])),
        min_frequency_hz=positive("min_frequency_hz", values["min_frequency_hz"]),
        max_frequency_hz=(0.5 * nyquist_hz if values["max_frequency_hz"] is None else
                          _within("max_frequency_hz", values["max_frequency_hz"],
                                  high=nyquist_hz, high_open=True)))
    if not checked["min_frequency_hz"] < checked["max_frequency_hz"]:
        raise ValueError(f"min_frequency_hz={values['min_frequency_hz']!r}: must be below "
                         f"max_frequency_hz={checked['max_frequency_hz']!r}")
    # each method's own keys (only its defaults hold them)
    if "forgetting_factor" in values:
        checked["forgetting_factor"] = _within("forgetting_factor", values["forgetting_factor"],
                                               high=1.0)
    if "min_forgetting_factor" in values:
        checked["min_forgetting_factor"] = _within(
            "min_forgetting_factor", values["min_forgetting_factor"], high=1.0, high_open=True)
        checked["rate_gain"] = positive("rate_gain", values["rate_gain"])
    if "memory_time_s" in values:
        checked["memory_time_s"] = _within("memory_time_s", values["memory_time_s"], low=t_s)
        checked["fast_memory_time_s"] = _within("fast_memory_time_s",
                                                values["fast_memory_time_s"], low=t_s)
        checked["detection_ratio"] = _within("detection_ratio", values["detection_ratio"],
                                             low=1.0)
        checked["prefilter_cutoff_hz"] = _within(
            "prefilter_cutoff_hz", values["prefilter_cutoff_hz"], high=nyquist_hz,
            high_open=True)
        order = values["prefilter_order"]
        if (isinstance(order, bool) or not isinstance(order, (int, np.integer))
                or not 1 <= order <= 8):
            raise ValueError(f"prefilter_order={order!r}: must be an integer in 1..8")
        checked["prefilter_order"] = int(order)
    return RlsSettings(method=method, **checked)


# --- public API ---------------------------------------------------------------------------
@dataclasses.dataclass(frozen=True)
class RlsEstimate:
    """One accepted estimate: the running estimate at the end of a check window that passed.

    Attributes
    ----------
    time_s : float
        Time of the accepting sample, from the first sample fed to the tracker.
    sample_index : int
    omega_n_rad_s, sigma, zeta : float
        Modal parameters of the fitted model (``sigma**2 / omega_n**2`` is its static gain).
    operation_time_s : float
        Length of the check window that accepted it.
    convergence_ratio : float
        Spread (max - min) of ``omega_n`` over the window relative to ``omega_n``.
    misfit : float
        RMS a-priori error over RMS of the regression target, over about one window.
    excitation : float
        RMS of the regression's ``u`` over RMS of its ``y``, over about one window.
    forgetting_factor : float
        Mean forgetting factor over the window.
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
    forgetting_factor: float


@dataclasses.dataclass(frozen=True)
class ResonanceTrack:
    """The running estimate at every sample (NaN before the first update and wherever the
    fitted denominator gives no ``omega_n``: eq. 12 with ``(1 + a1 + a2) / (1 - a1 + a2) <= 0``,
    or real poles of the delta model), and the accepted estimates."""

    time_s: np.ndarray
    omega_n_rad_s: np.ndarray
    zeta: np.ndarray
    sigma: np.ndarray
    forgetting_factor: np.ndarray
    estimates: tuple[RlsEstimate, ...]


class _Tracker(RestartBookkeeping):
    """Online resonance tracker with the interface of the algebraic estimator.

    Feed it blocks of actuator and sensor samples with :meth:`update`; it returns the
    estimates accepted inside the block (one per passed check window). The state carries over
    between blocks, so the way a record is cut into blocks does not change the result. The
    public subclasses fix ``method`` and configure the kernel for it (``_configure``).

    Parameters
    ----------
    sample_time_s : float
        Sample time T_s of the data.
    **settings
        Any key of :func:`make_settings` for the subclass's method.

    Attributes
    ----------
    settings : RlsSettings
    restarts : int
        Check windows closed (whatever their outcome) plus re-initialisations.
    restart_counts : dict
        The same by cause: ``accepted``, ``unsettled``, ``unexcited``, ``out_of_range``,
        ``non_finite``, ``requested``.
    last_reset_reason : str
        Why the last window closed without an estimate, or the last reset; empty if none did.
    samples_seen : int
    running : RunningValues
        The running estimate and the spread of ``omega_n`` over the open window.
    forgetting_factor : float
        ``lambda`` of the last update.
    """

    method = ""
    CAUSES = _CAUSES
    _N_PARAMETERS = 5      # theta of eq. 12

    def __init__(self, sample_time_s: float, **settings):
        self.sample_time_s = positive("sample_time_s", sample_time_s)
        s = self.settings = make_settings(self.method, self.sample_time_s, **settings)
        n_window = int(round(s.check_window_s / self.sample_time_s))
        fs = np.zeros(_N_F_SETTINGS)
        ints = np.zeros(_N_I_SETTINGS, dtype=np.int64)
        fs[_F_LAMBDA] = 1.0
        fs[_F_LAMBDA_MIN] = 0.0
        fs[_F_ACCEPT_LAMBDA] = -1.0
        fs[_F_TOLERANCE] = s.tolerance
        fs[_F_MIN_EXCITATION] = -1.0 if s.min_excitation is None else s.min_excitation
        fs[_F_OMEGA_MIN] = 2.0 * math.pi * s.min_frequency_hz
        fs[_F_OMEGA_MAX] = 2.0 * math.pi * s.max_frequency_hz
        fs[_F_P0] = s.initial_covariance
        fs[_F_WINDOW_WEIGHT] = 1.0 / n_window
        fs[_F_STEP] = self.sample_time_s
        fs[_F_OMEGA_REF] = 1.0
        ints[_I_KIND] = _ARX
        ints[_I_FORGETTING] = _NO_FORGETTING
        ints[_I_WINDOW] = n_window
        ints[_I_HOLDOFF] = 2
        sos = self._configure(s, fs, ints)
        ints[_I_N_SOS] = sos.shape[0]
        self._fs, self._ints = fs, ints
        self._sos = np.ascontiguousarray(sos)
        self._zu = np.zeros((sos.shape[0], 2))
        self._zy = np.zeros((sos.shape[0], 2))
        self._theta = np.zeros(self._N_PARAMETERS)
        self._p = np.zeros((self._N_PARAMETERS, self._N_PARAMETERS))
        self._fstate = np.zeros(_N_F_STATE)
        self._start_bookkeeping()
        _reinitialise(self._theta, self._p, s.initial_covariance, self._fstate, self._istate)
        self._no_track = np.empty((0, _N_TRACK))

    def _configure(self, s: RlsSettings, fs: np.ndarray, ints: np.ndarray) -> np.ndarray:
        """Set the method's own kernel settings in ``fs`` and ``ints``; returns the
        prefilter's second-order sections (none here: plain RLS on eq. 12)."""
        return np.zeros((0, 6))

    @property
    def forgetting_factor(self) -> float:
        """The forgetting factor of the last update (1 before any)."""
        return float(self._fstate[_LAMBDA])

    def _describe_restart(self, cause: int, sample: int, t_s: float) -> str:
        where = f"at sample {sample} (t={t_s:.6f} s)"
        s = self.settings
        if cause == _UNSETTLED:
            return (f"omega_n not settled within tolerance={s.tolerance:g} over "
                    f"check_window_s={s.check_window_s:g} s {where}")
        if cause == _UNEXCITED:
            return f"input RMS below min_excitation={s.min_excitation:g} x output RMS {where}"
        if cause == _OUT_OF_RANGE:
            return (f"estimate not a damped mode in {s.min_frequency_hz:g}.."
                    f"{s.max_frequency_hz:g} Hz {where}")
        if cause == NON_FINITE:
            return f"non-finite input or fit {where}"
        return ""

    @property
    def running(self) -> RunningValues:
        """The running estimate, and the spread of ``omega_n`` over the open check window."""
        st = self._fstate
        n_w = int(self._istate[_WINDOW_N])
        ratio = ((st[_W_MAX] - st[_W_MIN]) / st[_OMEGA]
                 if n_w > 0 and math.isfinite(st[_OMEGA]) and math.isfinite(st[_W_MIN])
                 else math.nan)
        return RunningValues(float(st[_OMEGA]), float(st[_SIGMA]), float(st[_ZETA]),
                             float(ratio), n_w * self.sample_time_s)

    def reset(self, reason: str = "") -> None:
        """Re-initialise the fit (``theta(0) = 0``, ``P(0)``, ``L(0) = 0``); the regression
        history and the prefilter restart with the next sample."""
        _reinitialise(self._theta, self._p, self.settings.initial_covariance, self._fstate,
                      self._istate)
        self._count_reset(reason)

    def _run(self, u, y, track):
        u, y = block_arrays(u, y)
        n_window = int(self._ints[_I_WINDOW])
        out = np.empty((u.shape[0] // n_window + 1, _N_OUT))
        if track is None:
            track = self._no_track
        n_out = _track_block(u, y, self._fs, self._ints, self._sos, self._zu, self._zy,
                             self._theta, self._p, self._fstate, self._istate, out, track)
        h = self.sample_time_s
        window_s = n_window * h
        return [RlsEstimate(time_s=float(row[_OUT_SAMPLE] * h),
                            sample_index=int(row[_OUT_SAMPLE]),
                            omega_n_rad_s=float(row[_OUT_OMEGA]), sigma=float(row[_OUT_SIGMA]),
                            zeta=float(row[_OUT_ZETA]), operation_time_s=window_s,
                            convergence_ratio=float(row[_OUT_SPREAD]),
                            misfit=float(row[_OUT_MISFIT]),
                            excitation=float(row[_OUT_EXCITATION]),
                            forgetting_factor=float(row[_OUT_LAMBDA]))
                for row in out[:n_out].tolist()]

    def update(self, u, y) -> list[RlsEstimate]:
        """Process one block of actuator ``u`` and sensor ``y`` samples (volts).

        Returns the estimates accepted inside the block, oldest first.
        """
        return self._run(u, y, None)


class RlsTracker(_Tracker):
    """Plain RLS on eq. 12: eq. 5 with ``lambda = 1`` (seed 001, Sec. 3). Settings: the
    common keys of :func:`make_settings`."""

    method = "rls"


class FfRlsTracker(_Tracker):
    """FF-RLS on eq. 12: eq. 5 with the constant ``forgetting_factor`` (seed 001, Sec. 5.1).
    Settings: the common keys and ``forgetting_factor``."""

    method = "ff_rls"

    def _configure(self, s, fs, ints):
        ints[_I_FORGETTING] = _CONSTANT
        fs[_F_LAMBDA] = s.forgetting_factor
        return super()._configure(s, fs, ints)


class VffRlsTracker(_Tracker):
    """VFF-RLS on eq. 12: eq. 5 with ``lambda(k)`` of eqs. 8-10 (seed 001, Sec. 3).
    Settings: the common keys, ``min_forgetting_factor`` and ``rate_gain``."""

    method = "vff_rls"

    def _configure(self, s, fs, ints):
        ints[_I_FORGETTING] = _VARIABLE
        fs[_F_LAMBDA_MIN] = s.min_forgetting_factor
        fs[_F_RATE_GAIN] = s.rate_gain
        fs[_F_ACCEPT_LAMBDA] = 0.5 * (1.0 + s.min_forgetting_factor)
        return super()._configure(s, fs, ints)


class DeltaRlsTracker(_Tracker):
    """Ours: RLS on the prefiltered delta-operator model with change-detecting forgetting
    (module docstring, docs/rls.md). Settings: the common keys, ``memory_time_s``,
    ``fast_memory_time_s``, ``detection_ratio``, ``prefilter_cutoff_hz`` and
    ``prefilter_order``."""

    method = "delta_rls"
    _N_PARAMETERS = 4      # alpha_1, alpha_0, beta_0, beta_1

    def _configure(self, s, fs, ints):
        t_s = self.sample_time_s
        ints[_I_KIND] = _DELTA
        ints[_I_FORGETTING] = _DETECTING
        fs[_F_LAMBDA] = 1.0 - t_s / s.memory_time_s
        fs[_F_FAST_LAMBDA] = 1.0 - t_s / s.fast_memory_time_s
        fs[_F_DETECTION_RATIO] = s.detection_ratio
        fs[_F_SHORT_WEIGHT] = t_s / s.fast_memory_time_s
        fs[_F_LONG_WEIGHT] = t_s / (10.0 * s.memory_time_s)
        fs[_F_OMEGA_REF] = 2.0 * math.pi * s.prefilter_cutoff_hz
        fs[_F_STEP] = t_s * fs[_F_OMEGA_REF]
        sos = signal.butter(s.prefilter_order, s.prefilter_cutoff_hz, fs=1.0 / t_s,
                            output="sos")
        slowest = float(np.max(np.abs(signal.sos2zpk(sos)[1])))
        ints[_I_HOLDOFF] = 2 + int(math.ceil(math.log(1e-3) / math.log(slowest)))
        return sos


_TRACKERS = {cls.method: cls for cls in (RlsTracker, FfRlsTracker, VffRlsTracker,
                                         DeltaRlsTracker)}


def track_resonance(u, y, sample_time_s: float, method: str = "vff_rls",
                    **settings) -> ResonanceTrack:
    """The running resonance estimate at every sample of a record (one tracker pass).

    Parameters
    ----------
    u, y : array_like
        Actuator and sensor samples of equal length (volts).
    sample_time_s : float
    method : {"vff_rls", "ff_rls", "rls", "delta_rls"}
    **settings
        Any key of :func:`make_settings` for ``method``.
    """
    tracker = _TRACKERS[_tracker_name(method)](sample_time_s, **settings)
    n = np.shape(u)[0] if np.ndim(u) == 1 else 0
    track = np.empty((n, _N_TRACK))
    estimates = tracker._run(u, y, track)
    return ResonanceTrack(time_s=np.arange(n) * tracker.sample_time_s,
                          omega_n_rad_s=track[:, _TRACK_OMEGA], zeta=track[:, _TRACK_ZETA],
                          sigma=track[:, _TRACK_SIGMA],
                          forgetting_factor=track[:, _TRACK_LAMBDA], estimates=tuple(estimates))


def arx_to_modal(a1: float, a2: float, b_sum: float, sample_time_s: float):
    """``(omega_n_rad_s, zeta, sigma)`` of the bilinear ARX model of eq. 12 (inverted);
    ``b_sum = b0 + b1 + b2``. All NaN where ``(1 + a1 + a2) / (1 - a1 + a2) <= 0`` (no real
    ``omega_n``), ``sigma`` NaN where the static gain is not positive."""
    return _bilinear_modal(float(a1), float(a2), float(b_sum), 2.0 / sample_time_s)


def delta_to_modal(alpha_1: float, alpha_0: float, beta_0: float, sample_time_s: float):
    """``(omega_n_rad_s, zeta, sigma)`` of the delta-operator model with time in seconds
    (``delta**2 y + alpha_1 delta y + alpha_0 y = beta_0 u + ...``), mapped exactly for a
    zero-order hold. NaN unless the poles are complex."""
    return _delta_modal(float(alpha_1), float(alpha_0), float(beta_0), float(sample_time_s))
