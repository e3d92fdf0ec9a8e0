"""The PI² law: conditional-integrator PI² with the eq. (2) feed-forward (seed 003, Secs. 2.3
and 3), the kernel the rig runs as law ``pi2``, and its tuning rule.

The rig's sample loop calls :func:`step` once per sample with the reference ``r_k`` and the
ADC reading ``y_k`` (already through ``W_aa``: the paper's ``v``). Per sample the kernel

1. advances its model of ``W_aa W_rc`` driven by the last output and runs one step of scalar
   recursive least squares on ``y_k = K_d φ_k``, ``φ_k = K_a (W_aa W_rc u)_k`` (Sec. 2.3)::

       g = P φ / (λ + φ P φ),   K_d += g (y - K_d φ),   P = min((1 - g φ) P / λ, P_max)

   with ``K_d`` projected onto ``[k_d_min, k_d_max]``;
2. filters the reference, ``ρ_k = W_aa r`` (eq. 3), and forms ``ε_k = y_k - ρ_k``;
3. computes the feed-forward of eq. (2),
   ``u_F = (r'' + √2 ω_c r' + ω_c² r) / (K_d K_a ω_c²)``, from the parabola through
   ``r_k, r_{k-1}, r_{k-2}`` at ``t_k + τ_s/2``;
4. forms the sliding variable ``ς = k_ii ∫∫ε + k_i ∫ε + k_p ε`` (eqs. 3, 7 with ``μ = β_K``)
   and ``u_K = -ς`` limited to ``[-β_K, β_K]`` (eq. 5) and to the DAC headroom
   ``[u_min - u_F, u_max - u_F]``, and returns ``u = u_F + u_K``;
5. advances the integrators over the coming sample, exactly: unsaturated ``(∫ε)' = ε``,
   ``(∫∫ε)' = ∫ε`` (eq. 8); saturated ``(∫ε)' = -k0 ∫∫ε - k1 ∫ε - u_K / k_p`` (eq. 9,
   ``k0 = k_ii/k_p``, ``k1 = k_i/k_p``) by its matrix exponential.

At a retune the integrators are set so that ``u_F' - ς' = u_F - ς`` (bumpless). The gains come
from the linear analysis of ``pi2_analysis.py``; :func:`pi2_loop_for` is the rule that
recomputes them for an estimate. ``docs/conditional_pi2.md`` has the readings of the paper
settled here (the sign slip of eq. 6, ``μ``, ``β_K`` and the DAC range, the exact modes, the
feed-forward's derivatives) and the measurements.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

import numpy as np

from nanopos_common.checks import positive
from nanopos_common.jit import jit

from . import pi2_analysis
from .contract import ControlLaw
from .pi2_analysis import Pi2Loop
from .pi_common import DEFAULT_RANGE_V, check_model_tuning, output_range

if TYPE_CHECKING:
    from .rig_context import RigContext

__all__ = ["LAW", "PARAM_NAMES", "PARAM_UNITS", "STATE_NAMES", "STATE_SIZE", "default_params",
           "params_from_loop", "step", "bumpless", "linear_model", "filtered_reference",
           "saturation_recovery", "tuning_rule", "pi2_loop_for", "PI2_K_P_RATIO",
           "PI2_K_II_RATIO", "PI2_SENSOR_CUTOFF_HZ"]

PARAM_NAMES = (
    "k_p", "k_i", "k_ii", "beta_k_v", "conditional", "u_min_v", "u_max_v", "sample_time_s",
    "reconstruction_cutoff_rad_s", "anti_aliasing_cutoff_rad_s", "amplifier_gain",
    "feedforward", "k_d_initial", "k_d_min", "k_d_max", "estimate_k_d",
    "ls_forgetting_factor", "ls_covariance_max",
)
"""The tuning, in the order of the parameter vector.

``k_p`` (V/V), ``k_i`` (V/(V s)), ``k_ii`` (V/(V s²)): the gains of eq. (8) on the error in
ADC volts. ``beta_k_v``: ``β_K`` of eq. (5). ``conditional``: 1 for the conditional integrators
of eqs. (3)-(10), 0 for the plain PI² of eq. (8) whose integrators always integrate (the
windup baseline; ``u_K`` is then limited by the DAC headroom only). ``u_min_v``,
``u_max_v``: the DAC range (and amplifier input limit) the output must stay in.
``sample_time_s``: the rig's sample time. ``reconstruction_cutoff_rad_s`` (``ω_c`` of eq. 2)
and ``anti_aliasing_cutoff_rad_s`` (``W_aa`` of eq. 3). ``amplifier_gain``: ``K_a``.
``feedforward``: 1 to add ``u_F`` of eq. (2). ``k_d_initial``, ``k_d_min``, ``k_d_max``: the
``K_d`` estimate's start and its projection interval (ADC volts per amplifier-output volt).
``estimate_k_d``: 1 to run the least squares, 0 to keep ``k_d_initial``.
``ls_forgetting_factor``: ``λ`` in (0, 1]. ``ls_covariance_max``: ``P_max`` (1/V²).
"""
PARAM_UNITS = ("V/V", "V/(V s)", "V/(V s²)", "V", "0/1", "V", "V", "s", "rad/s", "rad/s", "V/V",
               "0/1", "V/V", "V/V", "V/V", "0/1", "1", "1/V²")

STATE_NAMES = (
    "started", "int_error_v_s", "int2_error_v_s2", "error_v", "r_prev_v", "r_prev2_v",
    "r_prev3_v", "rho_v", "rho_rate_v_s", "u_prev_v", "model_rc_v", "model_rc_rate_v_s",
    "model_v", "model_rate_v_s", "k_d_estimate", "ls_covariance",
)
"""The state, in the order of the state vector: a started flag (the zero state is a law at
rest that initialises itself on its first sample); ``∫ε`` and ``∫∫ε`` (the eq. 8 integrals,
``σ2/k_p`` and ``σ1/k_p``); the last error ``ε``; the last three reference samples; ``ρ`` and
its rate; the last output; the regression model ``W_rc u`` and ``W_aa W_rc u`` with their
rates (per unit ``K_a``); the ``K_d`` estimate and its covariance ``P``."""
STATE_SIZE = len(STATE_NAMES)

(_STARTED, _INT, _INT2, _ERROR, _R1, _R2, _R3, _RHO, _RHO_RATE, _U_PREV, _RC, _RC_RATE, _MODEL,
 _MODEL_RATE, _K_D, _COV) = range(STATE_SIZE)

_SQRT2 = math.sqrt(2.0)
_DEFAULT_SAMPLE_TIME_S = 20e-6  # seed 003, Sec. 2.2


@jit
def _companion_transition(k0, k1, t):
    """``exp(A t)`` for ``A = [[0, 1], [-k0, -k1]]``, ``k0 > 0``, ``k1 >= 0`` (closed form).

    With ``a = -k1/2`` and ``d² = a² - k0``, ``exp(A t) = (ch - a sh) I + sh A`` where
    ``ch = e^{a t} cosh(d t)`` and ``sh = e^{a t} sinh(d t)/d`` (trigonometric for d² < 0).
    """
    a = -0.5 * k1
    disc = a * a - k0
    if disc > 0.0:
        d = math.sqrt(disc)
        slow = k0 / (a - d)  # = a + d without cancellation
        e_slow, e_fast = math.exp(slow * t), math.exp((a - d) * t)
        ch = 0.5 * (e_slow + e_fast)
        if d * t > 1e-6:
            sh = (e_slow - e_fast) / (2.0 * d)
        else:
            sh = math.exp(a * t) * t * (1.0 + (d * t) ** 2 / 6.0)
    elif disc < 0.0:
        w = math.sqrt(-disc)
        ea = math.exp(a * t)
        ch = ea * math.cos(w * t)
        if w * t > 1e-6:
            sh = ea * math.sin(w * t) / w
        else:
            sh = ea * t * (1.0 - (w * t) ** 2 / 6.0)
    else:
        ch = math.exp(a * t)
        sh = t * ch
    c0 = ch - a * sh
    return c0, sh, -k0 * sh, c0 - k1 * sh


@jit
def _butterworth_ramp(x, x_rate, u_prev, u_now, w, t):
    """Advance ``W = w² / (s² + √2 w s + w²)`` by ``t`` for an input linear from ``u_prev`` to
    ``u_now``; exact. State ``(x, x_rate)`` is the output and its rate."""
    k0, k1 = w * w, _SQRT2 * w
    slope = (u_now - u_prev) / t
    lag = k1 / k0 * slope  # the output trails a ramp by (√2 / w) times its slope
    p00, p01, p10, p11 = _companion_transition(k0, k1, t)
    dx, dr = x - (u_prev - lag), x_rate - slope
    return u_now - lag + p00 * dx + p01 * dr, slope + p10 * dx + p11 * dr


@jit
def _feedforward(r, r1, r2, k_d, k_a, w_rc, t):
    """Eq. (2) at ``t_k + t/2`` from the parabola through ``r_k, r_{k-1}, r_{k-2}``."""
    d1 = r - r1
    d2 = r - 2.0 * r1 + r2
    position = r + 0.5 * d1 + 0.375 * d2
    rate = (d1 + d2) / t
    acceleration = d2 / (t * t)
    inverse = acceleration + _SQRT2 * w_rc * rate + w_rc * w_rc * position  # W_rc^-1 r
    return inverse / (k_d * k_a * w_rc * w_rc)


@jit
def _advance_integrators(int1, int2, error, u_k, saturated, k_p, k_i, k_ii, t):
    """``(∫ε, ∫∫ε)`` one sample on, exact for the held ``error`` and ``u_K`` of this sample.

    Unsaturated: ``(∫ε)' = ε``, ``(∫∫ε)' = ∫ε``. Saturated (eq. 9 with ``μ = β_K``):
    ``(∫ε)' = -k0 ∫∫ε - k1 ∫ε - u_K/k_p``. An integral whose gain is 0 is held at 0, and with
    ``k_p = 0`` (no sliding variable to leak through) the saturated mode holds both.
    """
    if k_i == 0.0 and k_ii == 0.0:
        return 0.0, 0.0
    if not saturated:
        new2 = int2 + t * int1 + 0.5 * t * t * error if k_ii != 0.0 else 0.0
        return int1 + t * error, new2
    if k_p == 0.0:
        return int1, int2
    k1 = k_i / k_p
    forcing = -u_k / k_p
    if k_ii == 0.0:
        rest = forcing / k1
        return rest + (int1 - rest) * math.exp(-k1 * t), 0.0
    k0 = k_ii / k_p
    rest = forcing / k0
    p00, p01, p10, p11 = _companion_transition(k0, k1, t)
    return p10 * (int2 - rest) + p11 * int1, rest + p00 * (int2 - rest) + p01 * int1


@jit
def step(params, state, r, y):
    """One sample: ``u_k`` from ``r_k`` and the ADC reading ``y_k`` (eqs. 2-10); see module doc."""
    k_p, k_i, k_ii, beta_k = params[0], params[1], params[2], params[3]
    conditional = params[4] != 0.0
    u_lo, u_hi, t = params[5], params[6], params[7]
    w_rc, w_aa, k_a = params[8], params[9], params[10]
    feedforward = params[11] != 0.0
    k_d_lo, k_d_hi = params[13], params[14]
    estimate, forgetting, cov_max = params[15] != 0.0, params[16], params[17]

    if state[_STARTED] == 0.0:
        state[:] = 0.0
        state[_STARTED] = 1.0
        state[_R1] = r
        state[_R2] = r
        state[_R3] = r
        state[_K_D] = min(max(params[12], k_d_lo), k_d_hi)
        state[_COV] = cov_max
    else:
        # 1. the regression model of the last output, then least squares on y = K_d phi
        rc_prev = state[_RC]
        state[_RC], state[_RC_RATE] = _butterworth_ramp(state[_RC], state[_RC_RATE],
                                                        state[_U_PREV], state[_U_PREV], w_rc, t)
        state[_MODEL], state[_MODEL_RATE] = _butterworth_ramp(state[_MODEL], state[_MODEL_RATE],
                                                              rc_prev, state[_RC], w_aa, t)
        if estimate:
            phi = k_a * state[_MODEL]
            cov = state[_COV]
            gain = cov * phi / (forgetting + phi * cov * phi)
            k_d = state[_K_D] + gain * (y - state[_K_D] * phi)
            state[_K_D] = min(max(k_d, k_d_lo), k_d_hi)
            state[_COV] = min((1.0 - gain * phi) * cov / forgetting, cov_max)
        # 2. rho = W_aa r over the last sample
        state[_RHO], state[_RHO_RATE] = _butterworth_ramp(state[_RHO], state[_RHO_RATE],
                                                          state[_R1], r, w_aa, t)
    error = y - state[_RHO]

    # 3. feed-forward, eq. (2)
    u_f = _feedforward(r, state[_R1], state[_R2], state[_K_D], k_a, w_rc, t) if feedforward \
        else 0.0

    # 4. sliding variable (3) with mu = beta_K, control (5) within beta_K and the DAC headroom
    u_k_star = -(k_ii * state[_INT2] + k_i * state[_INT] + k_p * error)
    u_k = u_k_star
    if conditional:
        u_k = min(max(u_k, -beta_k), beta_k)
    u_k = min(max(u_k, u_lo - u_f), u_hi - u_f)
    saturated = conditional and u_k != u_k_star

    # 5. integrators over the coming sample
    state[_INT], state[_INT2] = _advance_integrators(state[_INT], state[_INT2], error, u_k,
                                                     saturated, k_p, k_i, k_ii, t)
    u = min(max(u_f + u_k, u_lo), u_hi)  # u_f + (u_hi - u_f) may round past u_hi
    state[_ERROR] = error
    state[_R3] = state[_R2]
    state[_R2] = state[_R1]
    state[_R1] = r
    state[_U_PREV] = u
    return u


@jit
def _filter_reference(reference, w, t, out):
    x, x_rate = 0.0, 0.0
    out[0] = 0.0
    for k in range(1, reference.shape[0]):
        x, x_rate = _butterworth_ramp(x, x_rate, reference[k - 1], reference[k], w, t)
        out[k] = x


def filtered_reference(reference_v, cutoff_rad_s: float, sample_time_s: float) -> np.ndarray:
    """``ρ = W_aa r`` sample by sample, as the kernel forms it (eq. 3), from rest.

    Parameters
    ----------
    reference_v : array_like
        Reference samples ``r_k`` from the law's first sample on.
    cutoff_rad_s, sample_time_s : float
        The anti-aliasing cut-off and the sample time of the tuning.

    Returns
    -------
    numpy.ndarray
        ``ρ_k``; ``ρ_k - y_k`` is the error ``e = -ε`` the controller acts on.
    """
    reference_v = np.ascontiguousarray(reference_v, dtype=float)
    out = np.empty_like(reference_v)
    if reference_v.size:
        _filter_reference(reference_v, positive("cutoff_rad_s", cutoff_rad_s),
                          positive("sample_time_s", sample_time_s), out)
    return out


def saturation_recovery(error_v, saturating, sample_time_s: float, band_v: float):
    """Peak error and settling time after each stretch of unavoidable saturation (Fig. 7).

    Parameters
    ----------
    error_v : array_like
        Tracking error per sample, e.g. ``ρ - y``.
    saturating : array_like of bool
        Where the output would exceed the DAC range without it, e.g. ``abs(u) > limit`` for
        the same run with a wide range. Each maximal run of True is one stretch; the window
        after a stretch runs to the start of the next one, so the record's tail after the last
        stretch is not a window (it may be too short to settle in).
    sample_time_s : float
        The sample time.
    band_v : float
        The error band the output has settled in.

    Returns
    -------
    peaks_v, settling_s : numpy.ndarray
        One entry per window: the largest ``abs(error)`` in it, and the time from the end of
        the stretch until ``abs(error)`` stays within ``band_v``; NaN if it is outside the band
        at the end of the window (not settled before saturating again, e.g. a limit cycle).
    """
    error = np.abs(np.asarray(error_v, dtype=float))
    saturating = np.asarray(saturating, dtype=bool)
    if error.shape != saturating.shape or error.ndim != 1:
        raise ValueError(f"error_v and saturating must be 1-D of one length, got "
                         f"{error.shape} and {saturating.shape}")
    t = positive("sample_time_s", sample_time_s)
    band = positive("band_v", band_v)
    edges = np.diff(saturating.astype(np.int8))
    ends = np.nonzero(edges == -1)[0] + 1
    starts = np.nonzero(edges == 1)[0] + 1
    peaks, settling = [], []
    for end in ends:
        later = starts[starts > end]
        if not later.size:
            break
        window = error[end:later[0]]
        outside = np.nonzero(window > band)[0]
        peaks.append(float(window.max()))
        if outside.size == 0:
            settling.append(0.0)
        elif outside[-1] == window.size - 1:
            settling.append(math.nan)
        else:
            settling.append(float(outside[-1] + 1) * t)
    return np.array(peaks), np.array(settling)


def _flag(name: str, value) -> float:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be a bool, got {value!r}")
    return 1.0 if value else 0.0


def default_params() -> np.ndarray:
    """The law switched off: no gains, no feed-forward, so ``u`` holds 0."""
    nyquist_rad_s = math.pi / _DEFAULT_SAMPLE_TIME_S
    return np.array([0.0, 0.0, 0.0, 0.0, 1.0, -DEFAULT_RANGE_V, DEFAULT_RANGE_V,
                     _DEFAULT_SAMPLE_TIME_S, nyquist_rad_s, nyquist_rad_s, 1.0, 0.0, 1.0, 0.5,
                     2.0, 0.0, 1.0, 0.0])


def params_from_loop(loop: Pi2Loop, *, sample_time_s: float, u_min_v: float, u_max_v: float,
                     beta_k_v: float, conditional: bool = True, feedforward: bool = True,
                     amplifier_gain: float = 1.0, sensor_gain_v_per_um: float = 1.0,
                     k_d_initial: float | None = None, k_d_range: float = 2.0,
                     estimate_k_d: bool = True, ls_forgetting_factor: float = 0.9999,
                     ls_covariance_max: float = 1e-3) -> np.ndarray:
    """The kernel's parameter vector for a loop of the Sec. 4 analysis (``analyze(...).pi2_loop``).

    Parameters
    ----------
    loop : Pi2Loop
        Gains ``k_p, k_i, k_ii`` of eq. (8) in V/µm, V/(µm s), V/(µm s²) and the cut-off of both
        Butterworth filters (Table 2); ``loop.beta0 / loop.omega0_rad_s**2`` is the stage's
        ``K_d`` (Sec. 2.3) in µm/V.
    sample_time_s : float
        The rig's sample time.
    u_min_v, u_max_v : float
        The DAC range (and amplifier input limit) the output must stay in.
    beta_k_v : float
        ``β_K`` of eq. (5), > 0.
    conditional, feedforward, estimate_k_d : bool
        Conditional integrators (else plain PI², the windup baseline); the eq. (2)
        feed-forward; the online least squares for ``K_d`` (else ``K_d`` stays at its start).
    amplifier_gain : float
        ``K_a`` of eq. (2).
    sensor_gain_v_per_um : float
        ADC volts per µm, to move the gains and ``K_d`` from µm to ADC volts.
    k_d_initial : float or None
        Start of the ``K_d`` estimate in ADC volts per amplifier volt; ``None`` takes the
        loop's model value.
    k_d_range : float
        The estimate is projected onto ``[k_d_initial / k_d_range, k_d_initial * k_d_range]``.
    ls_forgetting_factor : float
        ``λ`` in (0, 1]; the default 0.9999 remembers about 1e4 samples (0.2 s at 50 kHz).
    ls_covariance_max : float
        ``P_max`` in 1/V², the least squares' start and cap.

    Returns
    -------
    numpy.ndarray
        The parameter vector in the order of :data:`PARAM_NAMES`.

    Raises
    ------
    ValueError
        If the loop has no filters, ``k_p`` is 0 while ``k_i`` or ``k_ii`` is not (eq. 8's
        map to eqs. 3-4 divides by ``k_p``), the range is empty, a number is out of range or
        a flag is not a bool.
    """
    if not isinstance(loop, Pi2Loop):
        raise ValueError(f"loop must be a Pi2Loop, got {loop!r}")
    if loop.cutoff_hz is None:
        raise ValueError("loop must have its filters (cutoff_hz); eqs. 2-3 invert and use them")
    if loop.k_p == 0.0 and (loop.k_i > 0.0 or loop.k_ii > 0.0):
        raise ValueError("loop.k_p must be > 0 with integral action (k1 = k_i/k_p, k0 = k_ii/k_p)")
    t = positive("sample_time_s", sample_time_s)
    u_min_v, u_max_v = output_range(u_min_v, u_max_v)
    beta_k = positive("beta_k_v", beta_k_v)
    k_a = positive("amplifier_gain", amplifier_gain)
    gain = positive("sensor_gain_v_per_um", sensor_gain_v_per_um)
    k_d = (loop.beta0 / loop.omega0_rad_s**2 * gain if k_d_initial is None
           else positive("k_d_initial", k_d_initial))
    spread = positive("k_d_range", k_d_range)
    if spread < 1.0:
        raise ValueError(f"k_d_range must be >= 1, got {k_d_range!r}")
    forgetting = positive("ls_forgetting_factor", ls_forgetting_factor)
    if forgetting > 1.0:
        raise ValueError(f"ls_forgetting_factor must be in (0, 1], got {ls_forgetting_factor!r}")
    cov = positive("ls_covariance_max", ls_covariance_max, allow_zero=True)
    cutoff_rad_s = 2.0 * math.pi * loop.cutoff_hz
    if loop.cutoff_hz > 0.5 / t:
        raise ValueError(f"loop.cutoff_hz {loop.cutoff_hz!r} is above the Nyquist frequency "
                         f"{0.5 / t!r} Hz")
    return np.array([loop.k_p / gain, loop.k_i / gain, loop.k_ii / gain, beta_k,
                     _flag("conditional", conditional), float(u_min_v), float(u_max_v), t,
                     cutoff_rad_s, cutoff_rad_s, k_a, _flag("feedforward", feedforward), k_d,
                     k_d / spread, k_d * spread, _flag("estimate_k_d", estimate_k_d),
                     forgetting, cov])


def _ramp_coefficients(w: float, t: float) -> np.ndarray:
    """:func:`_butterworth_ramp` as a matrix: rows ``(x, x_rate)`` one sample on, columns
    ``(x, x_rate, u_prev, u_now)``."""
    p00, p01, p10, p11 = _companion_transition(w * w, _SQRT2 * w, t)
    lag = _SQRT2 / (w * t)  # the ramp's lag per unit input step, (√2 / w) / t
    return np.array([
        [p00, p01, lag - p00 * (1.0 + lag) + p01 / t, 1.0 - lag * (1.0 - p00) - p01 / t],
        [p10, p11, -1.0 / t - p10 * (1.0 + lag) + p11 / t, (1.0 - p11) / t + p10 * lag],
    ])


def _feedforward_coefficients(k_d: float, k_a: float, w: float, t: float) -> np.ndarray:
    """:func:`_feedforward` as weights of ``(r_k, r_{k-1}, r_{k-2})``: eq. (2) on the
    parabola through them at ``t_k + t/2``."""
    position = np.array([1.875, -1.25, 0.375])
    rate = np.array([2.0, -3.0, 1.0]) / t
    acceleration = np.array([1.0, -2.0, 1.0]) / (t * t)
    return (acceleration + _SQRT2 * w * rate + w * w * position) / (k_d * k_a * w * w)


def linear_model(params: np.ndarray, sample_time_s: float):
    """The kernel's per-sample arithmetic, unsaturated, as a discrete state space.

    State ``x_k = [∫ε, ∫∫ε, ρ, ρ', r_{k-1}, r_{k-2}]`` (the kernel's state before sample
    ``k``), inputs ``[r_k, y_k]``::

        x_{k+1} = A x_k + B [r_k, y_k],   u_k = C x_k + D [r_k, y_k]

    Per sample: ``ρ`` advanced exactly for a reference linear between samples (eq. 3),
    ``ε = y - ρ``, ``u = u_F - (k_ii ∫∫ε + k_i ∫ε + k_p ε)`` (eqs. 2, 7, 8) and the
    integrators of the unsaturated mode stepped exactly for the held ``ε``. ``u_F`` uses
    ``K_d`` frozen at the tuning's start (``k_d_initial`` projected onto
    ``[k_d_min, k_d_max]``); the least-squares model states do not reach ``u`` then and are
    left out. From a kernel at rest and ``r_0 = 0`` the model is the kernel exactly while
    ``u_K`` stays inside its limits and ``K_d`` does not move (``estimate_k_d = 0``).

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
        If the tuning's sample time differs from ``sample_time_s``, its output range is
        empty, a filter cut-off is not in ``(0, π / sample_time_s]``, or ``K_a`` or (with the
        feed-forward on) ``K_d`` is not positive.
    """
    params = np.asarray(params, dtype=float)
    k_p, k_i, k_ii = params[0], params[1], params[2]
    u_lo, u_hi, t = params[5], params[6], params[7]
    w_rc, w_aa, k_a = params[8], params[9], params[10]
    check_model_tuning(t, sample_time_s, u_lo, u_hi)
    for name, w in (("reconstruction_cutoff_rad_s", w_rc), ("anti_aliasing_cutoff_rad_s", w_aa)):
        if not 0.0 < w <= math.pi / t:
            raise ValueError(f"{name} must be in (0, {math.pi / t!r}], got {w!r}")
    if not k_a > 0.0:
        raise ValueError(f"amplifier_gain must be > 0, got {k_a!r}")
    feedforward = np.zeros(3)
    if params[11] != 0.0:
        k_d = min(max(params[12], params[13]), params[14])
        if not k_d > 0.0:
            raise ValueError(f"the K_d estimate's start must be > 0, got {k_d!r}")
        feedforward = _feedforward_coefficients(k_d, k_a, w_rc, t)
    ramp = _ramp_coefficients(w_aa, t)
    a, b = np.zeros((6, 6)), np.zeros((6, 2))
    a[2:4, 2:5], b[2:4, 0] = ramp[:, :3], ramp[:, 3]  # ρ, ρ' one sample on
    error_x = -a[2]  # ε = y - ρ_k, ρ_k the advanced ρ
    error_in = np.array([-b[2, 0], 1.0])
    if k_i != 0.0 or k_ii != 0.0:
        a[0, 0] = 1.0
        a[0] += t * error_x
        b[0] = t * error_in
        if k_ii != 0.0:
            a[1, :2] = t, 1.0
            a[1] += 0.5 * t * t * error_x
            b[1] = 0.5 * t * t * error_in
    b[4, 0] = 1.0  # r_{k-1} <- r_k
    a[5, 4] = 1.0  # r_{k-2} <- r_{k-1}
    c = np.array([-k_i, -k_ii, 0.0, 0.0, feedforward[1], feedforward[2]]) - k_p * error_x
    d = np.array([feedforward[0], 0.0]) - k_p * error_in
    return a, b, c, d


def _feedforward_now(params: np.ndarray, state: np.ndarray) -> float:
    """``u_F`` of the last sample under ``params`` (0 with the feed-forward off)."""
    if params[11] == 0.0:
        return 0.0
    return float(_feedforward(state[_R1], state[_R2], state[_R3], state[_K_D], params[10],
                              params[8], params[7]))


def bumpless(old_params: np.ndarray, new_params: np.ndarray, state: np.ndarray) -> np.ndarray:
    """State for ``new_params`` under which ``u_F - ς`` stays what it was (see module doc).

    Parameters
    ----------
    old_params, new_params : numpy.ndarray
        Tunings in the order of :data:`PARAM_NAMES`.
    state : numpy.ndarray
        The state after the last sample under ``old_params``; not modified.

    Returns
    -------
    numpy.ndarray
        The state to start ``new_params`` from. A law that has not run yet is returned as is;
        without integral action in the new tuning the integrals are 0 and ``u`` may jump.
    """
    new_state = np.array(state, dtype=float)
    if new_state[_STARTED] == 0.0:
        return new_state
    k_p, k_i, k_ii = old_params[0], old_params[1], old_params[2]
    n_p, n_i, n_ii = new_params[0], new_params[1], new_params[2]
    error = state[_ERROR]
    sliding = k_ii * state[_INT2] + k_i * state[_INT] + k_p * error
    target = sliding + _feedforward_now(new_params, state) - _feedforward_now(old_params, state)
    double = k_ii * state[_INT2]  # the double-integral contribution carries over
    if n_i != 0.0:
        new_state[_INT2] = double / n_ii if n_ii != 0.0 else 0.0
        new_state[_INT] = (target - n_ii * new_state[_INT2] - n_p * error) / n_i
    elif n_ii != 0.0:
        new_state[_INT2] = (target - n_p * error) / n_ii
        new_state[_INT] = 0.0
    else:
        new_state[_INT] = new_state[_INT2] = 0.0
    new_state[_K_D] = min(max(state[_K_D], new_params[13]), new_params[14])
    new_state[_COV] = min(state[_COV], new_params[17])
    return new_state


# --- the tuning rule (seed 003, Sec. 4, recomputed for an estimate) ---------------------------

PI2_SENSOR_CUTOFF_HZ = 100e3
"""The sensor of seed 003, eq. (11) (the ADE 6810 probe, Sec. 4.1) that ``k_p*`` refers to."""

_TABLE_1 = (0.0139, 2.0 * math.pi * 781.0, 2.36e6)  # seed 003: zeta, omega0 (rad/s), beta0

PI2_K_P_RATIO = 0.1 / pi2_analysis.proportional_gain_limit(*_TABLE_1, PI2_SENSOR_CUTOFF_HZ)
"""Sec. 4.4's ``k_p = 0.1`` V/µm as a fraction of the Table 1 stage's ``k_p*`` (eq. 12)."""

PI2_K_II_RATIO = 5.7e6 * _TABLE_1[2] / _TABLE_1[1] ** 2 / (2.0 * math.pi * 850.0) ** 2
"""Sec. 4.4's ``k_ii = 5.7e6`` with the filters at 850 Hz (Fig. 3) as ``k_ii K_d / ω_c²``,
``K_d = β0/ω0²`` of Table 1: 0.0196, so the double integral's loop gain ``k_ii K_d / ω²`` is 1
at 0.14 ``ω_c``."""

_MARGIN_SCAN = np.logspace(-2.0, 3.0, 31)  # k_i / k_i*, steps of 47 %


def _integral_gain_margin(loop: Pi2Loop) -> float:
    """Sec. 4.4's integral margin at ``loop.cutoff_hz``: ``pi2_analysis.integral_gain_margin``
    on a 31-point scan of 1e-2 to 1e3 times ``k_i*`` instead of its 321 points, the first
    stable-to-unstable step refined by Brent; 0 or inf as there."""
    k_i_star = pi2_analysis.integral_gain_limit(loop.zeta, loop.omega0_rad_s, loop.beta0)

    def abscissa(k_i):
        return pi2_analysis.spectral_abscissa_rad_s(dataclasses.replace(loop, k_i=float(k_i)))

    previous = 0.0
    for k_i in k_i_star * _MARGIN_SCAN:
        if abscissa(k_i) >= 0.0:
            if previous == 0.0:
                return 0.0
            import scipy.optimize  # here: the launcher validates scenarios without it

            return scipy.optimize.brentq(abscissa, previous, k_i, xtol=1e-12, rtol=1e-12)
        previous = k_i
    return math.inf


def pi2_loop_for(omega_n_rad_s: float, zeta: float, sigma: float, *, cutoff_hz: float | None,
                 sample_time_s: float) -> Pi2Loop:
    """The seed 003 Sec. 4 PI² tuning for a one-mode estimate and given Butterworth filters.

    With ``β0 = sigma**2`` (eq. 1; DAC volts to ADC volts, so the gains act on ADC volts)
    and ``K_d = β0 / ω0²``:

    * ``k_p = PI2_K_P_RATIO · k_p*``, ``k_p*`` of eq. (12) for the sensor of Sec. 4.1;
    * ``k_ii = PI2_K_II_RATIO · ω_c² / K_d``, tied to the filters rather than to ``k_i*``
      (eq. 13, ``∝ ζ``): with the filters near the mode they, not the stage's damping, set
      the loop, and the eq. (14) optimum ``k_i`` is the same for any ``ζ`` (7.55-7.58
      Table 1 ``k_i*`` for ``ζ`` from 0.005 to 0.028, ``docs/conditional_pi2.md``);
    * ``k_i`` the eq. (14) argmin along ``k_i`` at that ``k_ii`` (one row of Fig. 3) over
      ``(0, k_i margin]``, the margin of the PI loop ``(k_p, k_i)`` at the cut-off
      (Sec. 4.4): 7.57 ``k_i*`` on Table 1 with the filters at 849.8 Hz (the paper's
      hand-picked 8.4 is not the argmin, ``docs/pi2.md``).

    On Table 1 this is the paper's ``k_p = 0.1`` and, at 850 Hz, ``k_ii = 5.7e6``; every gain
    scales with ``1 / K_d`` when the stage's gain changes.

    Parameters
    ----------
    omega_n_rad_s, zeta, sigma : float
        The estimate (seed 000, eq. 1): ``ω0``, ``ζ``, ``σ`` with ``β0 = σ²``.
    cutoff_hz : float or None
        The cut-off of both filters (Table 2); ``None`` takes the Sec. 4.4 optimum for the
        PI loop ``(k_p, k_i*)``, searched up to the Nyquist frequency.
    sample_time_s : float
        Sets the Nyquist frequency, the upper end of the eq. (14) grid.

    Returns
    -------
    pi2_analysis.Pi2Loop

    Raises
    ------
    ValueError
        If the estimate is not a valid stage (``pi2_analysis.Pi2Loop``), the PI loop has no
        finite integral margin, or no ``k_i`` in it gives a stable PI² loop.
    """
    beta0 = sigma * sigma
    k_d = beta0 / omega_n_rad_s**2
    k_i_star = pi2_analysis.integral_gain_limit(zeta, omega_n_rad_s, beta0)
    k_p = PI2_K_P_RATIO * pi2_analysis.proportional_gain_limit(zeta, omega_n_rad_s, beta0,
                                                               PI2_SENSOR_CUTOFF_HZ)
    nyquist_hz = 0.5 / sample_time_s
    pi_loop = Pi2Loop(zeta, omega_n_rad_s, beta0, cutoff_hz or nyquist_hz, k_p, k_i_star)
    if cutoff_hz is None:
        best_hz, _ = pi2_analysis.optimal_cutoff_hz(pi_loop, max_cutoff_hz=nyquist_hz)
        pi_loop = dataclasses.replace(pi_loop, cutoff_hz=best_hz)
    k_i_margin = _integral_gain_margin(pi_loop)
    if not 0.0 < k_i_margin < math.inf:
        raise ValueError(f"the PI loop at {pi_loop.cutoff_hz:.1f} Hz has no finite integral "
                         f"margin ({k_i_margin!r})")
    cutoff_rad_s = 2.0 * math.pi * pi_loop.cutoff_hz
    row = dataclasses.replace(pi_loop, k_ii=PI2_K_II_RATIO * cutoff_rad_s**2 / k_d)
    k_i = pi2_analysis.optimal_integral_gain(
        row, k_i_max=k_i_margin, frequency_hz=pi2_analysis.objective_frequencies_hz(nyquist_hz))
    return dataclasses.replace(row, k_i=k_i)


def tuning_rule(omega_n_rad_s: float, zeta: float, sigma: float, rig: RigContext) -> np.ndarray:
    """The ``pi2`` tuning for the rig's filters (the Sec. 4.4 optimum where it has none)."""
    rc_hz, aa_hz = rig.reconstruction_cutoff_hz, rig.anti_aliasing_cutoff_hz
    if not math.isclose(rc_hz, aa_hz, rel_tol=1e-9):
        raise ValueError(f"pi2 needs equal reconstruction and anti-aliasing cut-offs (seed 003, "
                         f"Sec. 2.2), got {rc_hz:g} and {aa_hz:g} Hz")
    loop = pi2_loop_for(omega_n_rad_s, zeta, sigma, cutoff_hz=rc_hz or None,
                        sample_time_s=rig.sample_time_s)
    return params_from_loop(loop, sample_time_s=rig.sample_time_s, u_min_v=rig.dac_min_v,
                            u_max_v=rig.dac_max_v, beta_k_v=rig.beta_k_v)


LAW = ControlLaw(name="pi2", law_id=5, param_names=PARAM_NAMES, param_units=PARAM_UNITS,
                 state_size=STATE_SIZE, default_params=default_params, step=step,
                 linear_model=linear_model, tuning_rule=tuning_rule, bumpless=bumpless)
