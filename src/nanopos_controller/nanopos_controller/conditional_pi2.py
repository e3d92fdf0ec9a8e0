"""Conditional-integrator PI² with the eq. (2) feed-forward (seed 003, Secs. 2.3 and 3).

The rig's sample loop calls :func:`step` once per sample with the reference ``r_k`` and the
ADC reading ``y_k`` (already through the anti-aliasing filter ``W_aa``: it is the paper's
``v``). Per sample the kernel

1. advances its model of ``W_aa W_rc`` driven by the last output and regresses ``y_k`` on it:
   the recursive least-squares estimate of the static gain ``K_d`` of Sec. 2.3;
2. filters the reference, ``ρ_k = W_aa r`` (eq. 3), and forms ``ε_k = y_k - ρ_k``;
3. computes the feed-forward ``u_F`` of eq. (2) with the current ``K_d`` estimate;
4. forms the sliding variable ``ς`` (eq. 3) and ``u_K`` (eq. 5), limited both by ``β_K`` and by
   the DAC headroom left after ``u_F``, and returns ``u = u_F + u_K`` (inside the DAC range);
5. advances the integrators over the coming sample, exactly, in the mode the sample is in.

Readings of the paper settled here (``docs/conditional_pi2.md`` has the evidence)
---------------------------------------------------------------------------------
* Eq. (6) has a sign slip: from (4) and (7), ``-ς + μ sat(ς/μ) = (μ/β_K)(u_K* - u_K)``, so
  ``σ2' = k2 ε + (μ/β_K)(u_K* - u_K)``. As printed, ``(u_K - u_K*)``, the saturated mode
  would push ``ς`` further out. Eqs. (8)-(10) and the inverse gain map below (8) are right.
* ``μ`` only scales ``σ1``, ``σ2`` and ``ς``; ``u`` does not depend on it. The kernel takes
  ``μ = β_K`` (``ς`` in volts, ``k2 = k_p``) and keeps the integrals of eq. (8) as its
  states, ``∫ε = σ2 / k_p`` and ``∫∫ε = σ1 / k_p``, so that ``ς = k_ii ∫∫ε + k_i ∫ε + k_p ε``
  and the saturated mode (9) reads ``(∫ε)' = -k0 ∫∫ε - k1 ∫ε - u_K / k_p`` with
  ``k0 = k_ii/k_p``, ``k1 = k_i/k_p``; its fixed point is ``k_ii ∫∫ε = -u_K``, ``∫ε = 0``,
  the ``(±μ/k0, 0)`` of Sec. 3.
* Switching condition: the unsaturated mode is ``u_K* = -ς`` inside the limits, where the
  limits are ``[-β_K, β_K]`` of eq. (5) intersected with the headroom the DAC range leaves
  after the feed-forward, ``[u_min - u_F, u_max - u_F]``. The paper's law limits ``u_K`` at
  ``β_K`` only; that prevents windup only while ``β_K`` is no larger than the headroom, since
  otherwise the DAC saturates first and the integrators, still in their unsaturated mode, wind
  up. With the DAC range in the tuning the saturated mode (9) starts whenever the DAC would
  clip, and its fixed point is the feedback actually applied. Where ``u_F`` alone is beyond
  the range, ``u_K`` is the headroom (negative on the upper side), and the output is the limit.
* Each mode is discretised exactly for the held error and held ``u_K`` of one sample: the
  unsaturated mode is a double integrator; the saturated mode's ``λ² + k1 λ + k0`` has, with
  the optimal tuning, a root at -1.16e5 rad/s (``1 - k1 τ_s = -1.34`` at 20 µs, so forward
  Euler diverges), so the kernel uses its matrix exponential. The mode is the one at the
  sample instant.
* ``ρ = W_aa r`` is advanced exactly for a reference that is linear between samples (a
  triangle is, away from its corners); the ``W_aa W_rc`` regression model is exact for
  ``W_rc`` (held output) and linear-between-samples for ``W_aa``.

Feed-forward (eq. 2)
--------------------
``u_F = (r'' + √2 ω_c r' + ω_c² r) / (K_d K_a ω_c²)`` with ``ω_c`` the reconstruction cut-off
and ``K_a`` the amplifier gain. The kernel sees only reference samples, so it takes ``r``,
``r'`` and ``r''`` from the parabola through ``r_k, r_{k-1}, r_{k-2}`` at ``t_k + τ_s/2``,
the middle of the sample the DAC holds ``u_k`` for: the hold then does not delay the
feed-forward (exact for a ramp). The paper asks ``r ∈ C²``; on the rig's triangle (a corner
in ``r'``) ``r''`` is a one-sample pulse of area ``Δr'`` at each corner, the sampled impulse,
which turns ``W_rc``'s output around with the reference. ``K_d`` is the static gain from
amplifier output to ADC volts (``β0/ω0²`` times the sensor gain, Sec. 2.3).

Least squares for ``K_d``
-------------------------
Scalar recursive least squares with forgetting factor ``λ`` on ``y_k = K_d φ_k``,
``φ_k = K_a (W_aa W_rc u)_k`` (the static approximation ``y ≈ K_d u_a`` of Sec. 2.3 with the
filters kept, so that their lag does not bias the estimate)::

    g = P φ / (λ + φ P φ),   K_d += g (y - K_d φ),   P = min((1 - g φ) P / λ, P_max)

``P`` starts at ``P_max``; the cap keeps ``P`` from growing without excitation. The estimate
is projected onto ``[k_d_min, k_d_max]`` so that the feed-forward never changes sign.

Linear model
------------
:func:`linear_model` is the unsaturated kernel as a discrete state space in ``[r_k, y_k]``
for the stability check (``stability.CONTROLLER_MODELS``), with ``K_d`` frozen at the
tuning's start value. The least squares only scales the feed-forward, a path from ``r``, and
moves ``K_d`` slowly (a memory of ``1/(1 - λ)`` = 1e4 samples by default); the check reads the
adaptive law with its parameter frozen.

Bumpless retuning
-----------------
At a swap the new integrator states are chosen so that the new law, fed the last error and
the last three reference samples, gives the output the old law would have given before
limiting: ``u_F' - ς' = u_F - ς``. The double-integral contribution ``k_ii ∫∫ε`` carries over
and ``∫ε`` takes up the rest (``∫∫ε`` does when the new ``k_i`` is 0). The ``K_d`` estimate and
all filter states carry over.
"""
from __future__ import annotations

import math
import numbers

import numpy as np

from nanopos_common.jit import jit

from .pi2 import Pi2Loop

__all__ = ["PARAM_NAMES", "STATE_NAMES", "STATE_SIZE", "default_params", "params_from_loop",
           "step", "bumpless", "linear_model", "filtered_reference", "saturation_recovery"]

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
_DEFAULT_RANGE_V = 10.0  # the rig's default converters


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
        _filter_reference(reference_v, _positive("cutoff_rad_s", cutoff_rad_s),
                          _positive("sample_time_s", sample_time_s), out)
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
    t = _positive("sample_time_s", sample_time_s)
    band = _positive("band_v", band_v)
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


def _positive(name: str, value, *, allow_zero: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real) \
            or not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        raise ValueError(f"{name} must be a finite number {'>=' if allow_zero else '>'} 0, "
                         f"got {value!r}")
    return float(value)


def _flag(name: str, value) -> float:
    if not isinstance(value, bool):
        raise ValueError(f"{name} must be a bool, got {value!r}")
    return 1.0 if value else 0.0


def default_params() -> np.ndarray:
    """The law switched off: no gains, no feed-forward, so ``u`` holds 0."""
    nyquist_rad_s = math.pi / _DEFAULT_SAMPLE_TIME_S
    return np.array([0.0, 0.0, 0.0, 0.0, 1.0, -_DEFAULT_RANGE_V, _DEFAULT_RANGE_V,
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
    t = _positive("sample_time_s", sample_time_s)
    for name, value in (("u_min_v", u_min_v), ("u_max_v", u_max_v)):
        if isinstance(value, bool) or not isinstance(value, numbers.Real) \
                or not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not u_min_v < u_max_v:
        raise ValueError(f"the range needs u_min_v < u_max_v, got [{u_min_v!r}, {u_max_v!r}]")
    beta_k = _positive("beta_k_v", beta_k_v)
    k_a = _positive("amplifier_gain", amplifier_gain)
    gain = _positive("sensor_gain_v_per_um", sensor_gain_v_per_um)
    k_d = (loop.beta0 / loop.omega0_rad_s**2 * gain if k_d_initial is None
           else _positive("k_d_initial", k_d_initial))
    spread = _positive("k_d_range", k_d_range)
    if spread < 1.0:
        raise ValueError(f"k_d_range must be >= 1, got {k_d_range!r}")
    forgetting = _positive("ls_forgetting_factor", ls_forgetting_factor)
    if forgetting > 1.0:
        raise ValueError(f"ls_forgetting_factor must be in (0, 1], got {ls_forgetting_factor!r}")
    cov = _positive("ls_covariance_max", ls_covariance_max, allow_zero=True)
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
    if not math.isclose(t, sample_time_s, rel_tol=1e-9):
        raise ValueError(f"tuning was made for sample_time_s={t!r}, the rig runs at "
                         f"{sample_time_s!r}")
    if not u_lo < u_hi:
        raise ValueError(f"output range needs u_min_v < u_max_v, got [{u_lo!r}, {u_hi!r}]")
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
