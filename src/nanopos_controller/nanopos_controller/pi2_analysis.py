"""The linear PI / PI² loop analysis of seed 003 (Eielsen et al., PI²-controller ... optimal
tuning): gain limits, optimal cut-off, eq. (14) tuning, margins, bandwidth.

The unsaturated conditional-integrator controller of the paper is the PI² law of eq. (8),
``u = k_p e + k_i ∫e + k_ii ∫∫e`` with ``e = ρ - v``. This module analyses the loop it closes
around the stage of eq. (1) (Table 1) with identical second-order Butterworth reconstruction
and anti-aliasing filters (Table 2)::

    r -> W_aa -> ρ -(+)-> e -> C(s) -> [D(s)] -> W_rc(s) -> G(s) ---> y
                  ^ -                                            |
                  +-- v <- W_aa(s) <- [S(s)] <-------------------+

``[D]`` is an optional half-sample ZOH delay (first-order Padé) and ``[S]`` the optional
first-order sensor of eq. (11); the paper's Sec. 4.4 analysis leaves both out, and so does
:func:`analyze` unless asked. ``M(s) = y/r`` is the complementary sensitivity of eq. (14)
(feedback only, no feed-forward of eq. (2)).

Units follow Table 1: displacement in µm, control in V, so ``beta0`` is in µm/(V s²),
``k_p`` in V/µm, ``k_i`` in V/(µm s) and ``k_ii`` in V/(µm s²). Frequencies are in Hz at the
edges (cut-offs, grids, results) and rad/s inside.

The kernel that runs this law in the rig is ``pi2_law.py``. ``docs/pi2.md`` has the readings
of the paper settled here (``k_p = 0.1`` as 0.1 V/µm, the sensor left out of the Sec. 4.4
loop, the sampling period entering only through the Nyquist frequency, eq. (14) on a
log-spaced grid) with their evidence.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from scipy import optimize

from nanopos_common.checks import positive

__all__ = [
    "OBJECTIVE_LOWER_HZ",
    "OBJECTIVE_POINTS",
    "Margins",
    "Pi2Analysis",
    "Pi2Loop",
    "StateSpace",
    "analyze",
    "bandwidth_hz",
    "closed_loop_state_space",
    "complementary_sensitivity",
    "flatness_objective",
    "integral_gain_limit",
    "integral_gain_margin",
    "loop_gain",
    "loop_phase_rad",
    "margins",
    "objective_frequencies_hz",
    "optimal_cutoff_hz",
    "optimal_integral_gain",
    "proportional_gain_limit",
    "spectral_abscissa_rad_s",
]

OBJECTIVE_LOWER_HZ = 1.0
"""Lowest frequency of the default eq. (14) grid."""
OBJECTIVE_POINTS = 2000
"""Number of log-spaced frequencies in the default eq. (14) grid."""

_BUTTERWORTH_ZETA = 1.0 / math.sqrt(2.0)  # Table 2
_SCAN_HZ = np.logspace(-2.0, 8.0, 20001)  # frequency scan for crossovers and bandwidth


def _zeta(name: str, value) -> float:
    value = positive(name, value)
    if not value < 1.0:
        raise ValueError(f"{name} must be in (0, 1), got {value!r}")
    return value


def _optional(name: str, value) -> float | None:
    """``None`` (the block left out) or a cut-off > 0."""
    return None if value is None else positive(name, value)


@dataclasses.dataclass(frozen=True)
class Pi2Loop:
    """One linear loop: stage eq. (1), Butterworth filters Table 2, PI² gains eq. (8).

    Parameters
    ----------
    zeta, omega0_rad_s, beta0 : float
        Stage of eq. (1): damping ratio in (0, 1), natural frequency, control gain µm/(V s²).
    cutoff_hz : float or None
        Cut-off ``f_c`` of both W_rc and W_aa (Table 2); ``None`` leaves the filters out.
    k_p, k_i, k_ii : float
        Gains of eq. (8), each >= 0 (V/µm, V/(µm s), V/(µm s²)).
    sensor_cutoff_hz : float or None
        Cut-off of the first-order sensor of eq. (11) in the feedback path; ``None`` (the
        paper's Sec. 4.4 model) leaves it out.
    delay_s : float
        Delay between controller and reconstruction filter, as a first-order Padé
        approximant ``(1 - s T/2) / (1 + s T/2)`` in both the state space and the frequency
        response; 0 leaves it out. A ZOH is ``sample_time_s / 2``.

    Use :func:`dataclasses.replace` to vary one field; it validates again.
    """

    zeta: float
    omega0_rad_s: float
    beta0: float
    cutoff_hz: float | None
    k_p: float
    k_i: float
    k_ii: float = 0.0
    sensor_cutoff_hz: float | None = None
    delay_s: float = 0.0

    def __post_init__(self):
        checked = {
            "zeta": _zeta("zeta", self.zeta),
            "omega0_rad_s": positive("omega0_rad_s", self.omega0_rad_s),
            "beta0": positive("beta0", self.beta0),
            "cutoff_hz": _optional("cutoff_hz", self.cutoff_hz),
            "k_p": positive("k_p", self.k_p, allow_zero=True),
            "k_i": positive("k_i", self.k_i, allow_zero=True),
            "k_ii": positive("k_ii", self.k_ii, allow_zero=True),
            "sensor_cutoff_hz": _optional("sensor_cutoff_hz", self.sensor_cutoff_hz),
            "delay_s": positive("delay_s", self.delay_s, allow_zero=True),
        }
        for name, value in checked.items():
            object.__setattr__(self, name, value)


class StateSpace(NamedTuple):
    """Closed loop ``x' = a x + b ρ``, ``y = c x`` from the anti-aliased reference ρ to y."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray


class Margins(NamedTuple):
    """Classical loop margins of ``L = C D W_rc G S W_aa`` (see :func:`margins`)."""

    gain_margin_db: float
    phase_crossover_hz: float
    phase_margin_deg: float
    gain_crossover_hz: float
    stable: bool


def proportional_gain_limit(zeta, omega0_rad_s, beta0, sensor_cutoff_hz) -> float:
    """Eq. (12): largest stable ``k_p`` of a P loop around eq. (1) with the sensor of eq. (11).

    ``k_p* = 2 ζ ω0 (ω0² + 2 ζ ω0 ω_c + ω_c²) / (ω_c β0)`` with
    ``ω_c = 2π sensor_cutoff_hz`` (Routh-Hurwitz on the third-order loop).
    """
    zeta = _zeta("zeta", zeta)
    w0 = positive("omega0_rad_s", omega0_rad_s)
    beta0 = positive("beta0", beta0)
    wc = 2.0 * math.pi * positive("sensor_cutoff_hz", sensor_cutoff_hz)
    return 2.0 * zeta * w0 * (w0**2 + 2.0 * zeta * w0 * wc + wc**2) / (wc * beta0)


def integral_gain_limit(zeta, omega0_rad_s, beta0) -> float:
    """Eq. (13): largest stable ``k_i`` of a pure I loop around eq. (1), ``2 ζ ω0³ / β0``."""
    zeta = _zeta("zeta", zeta)
    w0 = positive("omega0_rad_s", omega0_rad_s)
    beta0 = positive("beta0", beta0)
    return 2.0 * zeta * w0**3 / beta0


def _second_order(zeta: float, omega_rad_s: float, gain: float):
    """Eq. (1) as ``(a, b, c, d)`` with state (x, x')."""
    a = np.array([[0.0, 1.0], [-omega_rad_s**2, -2.0 * zeta * omega_rad_s]])
    return a, np.array([0.0, gain]), np.array([1.0, 0.0]), 0.0


def _series(blocks):
    """Cascade of SISO ``(a, b, c, d)`` blocks, first block first; empty is the identity."""
    a, b, c, d = np.zeros((0, 0)), np.zeros(0), np.zeros(0), 1.0
    for a2, b2, c2, d2 in blocks:
        n1, n2 = len(a), len(a2)
        top = np.hstack([a, np.zeros((n1, n2))])
        bottom = np.hstack([np.outer(b2, c), a2])
        a = np.vstack([top, bottom])
        b = np.concatenate([b, b2 * d])
        c = np.concatenate([d2 * c, c2])
        d = d2 * d
    return a, b, c, d


def _filters(loop: Pi2Loop):
    """Forward blocks u -> y and measurement blocks y -> v of ``loop``."""
    forward, measurement = [], []
    if loop.delay_s > 0.0:
        t = loop.delay_s
        forward.append((np.array([[-2.0 / t]]), np.array([1.0]), np.array([4.0 / t]), -1.0))
    if loop.cutoff_hz is not None:
        wc = 2.0 * math.pi * loop.cutoff_hz
        forward.append(_second_order(_BUTTERWORTH_ZETA, wc, wc**2))
    forward.append(_second_order(loop.zeta, loop.omega0_rad_s, loop.beta0))
    if loop.sensor_cutoff_hz is not None:
        ws = 2.0 * math.pi * loop.sensor_cutoff_hz
        measurement.append((np.array([[-ws]]), np.array([ws]), np.array([1.0]), 0.0))
    if loop.cutoff_hz is not None:
        wc = 2.0 * math.pi * loop.cutoff_hz
        measurement.append(_second_order(_BUTTERWORTH_ZETA, wc, wc**2))
    return forward, measurement


def closed_loop_state_space(loop: Pi2Loop) -> StateSpace:
    """State-space realisation of the closed loop (the ``A(f_c)`` of Sec. 4.4).

    States: controller integrators (∫e if ``k_i`` or ``k_ii`` is non-zero, ∫∫e if ``k_ii``
    is), then delay, W_rc, stage, sensor, W_aa, each present only if configured. With both filters
    and PI² gains this is the eighth-order loop of Sec. 4. The input is ρ = W_aa r, so
    ``M(s) = W_aa(s) c (sI - a)^-1 b``; W_aa on the reference is outside the loop and adds
    no eigenvalues.
    """
    forward, measurement = _filters(loop)
    ap, bp, cp, _ = _series(forward)  # ends in the stage, so strictly proper: y = cp xp
    aq, bq, cq, dq = _series(measurement)
    order = 2 if loop.k_ii else (1 if loop.k_i else 0)
    ac = np.array([[0.0, 0.0], [1.0, 0.0]])[:order, :order]
    bc = np.array([1.0, 0.0])[:order]
    cc = np.array([loop.k_i, loop.k_ii])[:order]
    dc = loop.k_p
    # e = ρ - v = ρ + err_row @ x, u = u_row @ x + k_p ρ
    nc, npl, nq = order, len(ap), len(aq)
    err_row = np.concatenate([np.zeros(nc), -dq * cp, -cq])
    u_row = np.concatenate([cc, np.zeros(npl + nq)]) + dc * err_row
    a = np.zeros((nc + npl + nq,) * 2)
    a[:nc, :nc] = ac
    a[:nc] += np.outer(bc, err_row)
    a[nc:nc + npl, nc:nc + npl] = ap
    a[nc:nc + npl] += np.outer(bp, u_row)
    a[nc + npl:, nc:nc + npl] = np.outer(bq, cp)
    a[nc + npl:, nc + npl:] = aq
    b = np.concatenate([bc, bp * dc, np.zeros(nq)])
    c = np.concatenate([np.zeros(nc), cp, np.zeros(nq)])
    return StateSpace(a, b, c)


def spectral_abscissa_rad_s(loop: Pi2Loop) -> float:
    """Largest real part of the closed-loop eigenvalues; < 0 means asymptotically stable."""
    return float(np.max(np.linalg.eigvals(closed_loop_state_space(loop).a).real))


def _factors(loop: Pi2Loop, frequency_hz):
    """``(C, D, W, G, S)`` evaluated at ``s = j 2π f``."""
    w = 2.0 * math.pi * np.asarray(frequency_hz, dtype=float)
    s = 1j * w
    controller = loop.k_p + loop.k_i / s + loop.k_ii / s**2
    delay = (1.0 - s * loop.delay_s / 2.0) / (1.0 + s * loop.delay_s / 2.0)
    if loop.cutoff_hz is None:
        butterworth = np.ones_like(s)
    else:
        wc = 2.0 * math.pi * loop.cutoff_hz
        butterworth = wc**2 / (s**2 + 2.0 * _BUTTERWORTH_ZETA * wc * s + wc**2)
    w0 = loop.omega0_rad_s
    stage = loop.beta0 / (s**2 + 2.0 * loop.zeta * w0 * s + w0**2)
    if loop.sensor_cutoff_hz is None:
        sensor = np.ones_like(s)
    else:
        ws = 2.0 * math.pi * loop.sensor_cutoff_hz
        sensor = ws / (s + ws)
    return controller, delay, butterworth, stage, sensor


def loop_gain(loop: Pi2Loop, frequency_hz) -> np.ndarray:
    """Open-loop frequency response ``L = C D W_rc G S W_aa`` at ``frequency_hz``."""
    controller, delay, butterworth, stage, sensor = _factors(loop, frequency_hz)
    return controller * delay * butterworth**2 * stage * sensor


def loop_phase_rad(loop: Pi2Loop, frequency_hz) -> np.ndarray:
    """Continuous (unwrapped) phase of :func:`loop_gain`, summed factor by factor.

    Each factor's phase is continuous in f > 0 (the controller's as long as ``k_i > 0`` or
    ``k_i = k_ii = 0``), so no numerical unwrapping is needed even at very light damping.
    """
    w = 2.0 * math.pi * np.asarray(frequency_hz, dtype=float)
    phase = np.arctan2(loop.k_i * w, loop.k_ii - loop.k_p * w**2) - math.pi
    phase -= 2.0 * np.arctan(w * loop.delay_s / 2.0)
    if loop.cutoff_hz is not None:
        wc = 2.0 * math.pi * loop.cutoff_hz
        phase -= 2.0 * np.arctan2(2.0 * _BUTTERWORTH_ZETA * wc * w, wc**2 - w**2)
    w0 = loop.omega0_rad_s
    phase -= np.arctan2(2.0 * loop.zeta * w0 * w, w0**2 - w**2)
    if loop.sensor_cutoff_hz is not None:
        phase -= np.arctan(w / (2.0 * math.pi * loop.sensor_cutoff_hz))
    return phase


def complementary_sensitivity(loop: Pi2Loop, frequency_hz) -> np.ndarray:
    """``M = y/r = W_aa C D W_rc G / (1 + L)`` at ``frequency_hz`` (Fig. 4, eq. 14)."""
    controller, delay, butterworth, stage, sensor = _factors(loop, frequency_hz)
    forward = controller * delay * butterworth * stage
    return butterworth * forward / (1.0 + forward * sensor * butterworth)


def _crossings(function, grid_hz):
    """Roots of ``function(f)`` bracketed by sign changes on ``grid_hz``, refined by Brent."""
    values = function(grid_hz)
    index = np.nonzero(np.signbit(values[:-1]) != np.signbit(values[1:]))[0]
    return [optimize.brentq(function, grid_hz[i], grid_hz[i + 1], xtol=1e-12, rtol=1e-12)
            for i in index]


def margins(loop: Pi2Loop) -> Margins:
    """Gain and phase margins of the loop (PI or PI², the ΔK and Ψ of Sec. 4.4).

    Crossovers are bracketed on a log grid from 0.01 Hz to 100 MHz and refined by Brent's
    method. The gain margin is the smallest factor, in dB, by which the loop gain can grow
    before a phase crossover (phase = -180° mod 360°) reaches |L| = 1, i.e. the smallest
    ``-20 log10 |L|`` over phase crossovers with ``|L| < 1`` (inf if there is none). The phase
    margin is ``phase + 180°`` wrapped to (-180°, 180°] at the gain crossover (|L| = 1) where
    it is smallest in magnitude (inf if there is none). ``stable`` is the eigenvalue verdict
    of :func:`spectral_abscissa_rad_s`; the margins of an unstable loop mean nothing.
    """
    def log_magnitude(f):
        return np.log(np.abs(loop_gain(loop, f)))

    phase = loop_phase_rad(loop, _SCAN_HZ)
    turns = np.floor((phase + math.pi) / (2.0 * math.pi))
    gain_margin_db, phase_crossover_hz = math.inf, math.nan
    for i in np.nonzero(turns[:-1] != turns[1:])[0]:
        target = 2.0 * math.pi * max(turns[i], turns[i + 1]) - math.pi
        f = optimize.brentq(lambda x: loop_phase_rad(loop, x) - target,
                            _SCAN_HZ[i], _SCAN_HZ[i + 1], xtol=1e-12, rtol=1e-12)
        db = -20.0 * math.log10(abs(loop_gain(loop, f)))
        if 0.0 < db < gain_margin_db:
            gain_margin_db, phase_crossover_hz = db, f
    phase_margin_deg, gain_crossover_hz = math.inf, math.nan
    for f in _crossings(log_magnitude, _SCAN_HZ):
        pm = math.degrees(float(loop_phase_rad(loop, f)) + math.pi)
        pm = 180.0 - (180.0 - pm) % 360.0
        if abs(pm) < abs(phase_margin_deg):
            phase_margin_deg, gain_crossover_hz = pm, f
    return Margins(gain_margin_db, phase_crossover_hz, phase_margin_deg, gain_crossover_hz,
                   spectral_abscissa_rad_s(loop) < 0.0)


def bandwidth_hz(loop: Pi2Loop) -> float:
    """Closed-loop bandwidth: lowest frequency where ``|M(j 2π f)|`` falls below -3 dB (1/√2).

    Measured against 1 (the reference), which is ``|M(0)|`` whenever ``k_i > 0``; inf if
    ``|M|`` never falls below 1/√2 up to 100 MHz.
    """
    def excess(f):
        return np.abs(complementary_sensitivity(loop, f)) - 1.0 / math.sqrt(2.0)

    values = excess(_SCAN_HZ)
    below = np.nonzero(values < 0.0)[0]
    if below.size == 0:
        return math.inf
    i = below[0]
    if i == 0:
        return float(_SCAN_HZ[0])
    return optimize.brentq(excess, _SCAN_HZ[i - 1], _SCAN_HZ[i], xtol=1e-12, rtol=1e-12)


def objective_frequencies_hz(upper_hz, *, lower_hz=OBJECTIVE_LOWER_HZ,
                             points=OBJECTIVE_POINTS) -> np.ndarray:
    """Default eq. (14) grid: ``points`` log-spaced frequencies, ``lower_hz`` to ``upper_hz``."""
    upper_hz = positive("upper_hz", upper_hz)
    lower_hz = positive("lower_hz", lower_hz)
    if not lower_hz < upper_hz:
        raise ValueError(f"lower_hz must be < upper_hz ({upper_hz!r}), got {lower_hz!r}")
    if isinstance(points, bool) or not isinstance(points, int) or points < 2:
        raise ValueError(f"points must be an integer >= 2, got {points!r}")
    return np.logspace(math.log10(lower_hz), math.log10(upper_hz), points)


def flatness_objective(loop: Pi2Loop, frequency_hz) -> float:
    """Eq. (14): ``J = mean over the grid of (1 - |M(j 2π f)|)**2``; inf if the loop is unstable.

    The paper leaves norm and grid open. This is the squared discrete L2 norm divided by the
    number of points, so on a log grid it approximates the integral over ``d(ln f)`` divided
    by the grid's log-width. Its minimiser depends on the grid spacing (log vs linear), barely
    on the grid's ends.
    """
    if spectral_abscissa_rad_s(loop) >= 0.0:
        return math.inf
    magnitude = np.abs(complementary_sensitivity(loop, frequency_hz))
    return float(np.mean((1.0 - magnitude) ** 2))


def _refined_minimum(function, grid, *, log: bool):
    """Grid minimum of ``function`` refined by bounded Brent between its grid neighbours."""
    values = np.array([function(x) for x in grid])
    if not np.any(np.isfinite(values)):
        return math.nan, math.inf
    i = int(np.argmin(values))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    if log:
        result = optimize.minimize_scalar(lambda x: function(10.0**x), method="bounded",
                                          bounds=(math.log10(lo), math.log10(hi)),
                                          options={"xatol": 1e-9})
        x = 10.0**result.x
    else:
        result = optimize.minimize_scalar(function, method="bounded", bounds=(lo, hi),
                                          options={"xatol": 1e-9 * hi})
        x = result.x
    if result.fun > values[i]:
        return float(grid[i]), float(values[i])
    return float(x), float(result.fun)


def optimal_cutoff_hz(loop: Pi2Loop, *, max_cutoff_hz, min_cutoff_hz=1.0):
    """Sec. 4.4: the filter cut-off minimising the largest real part of the closed-loop eigenvalues.

    Searches ``f_c`` in ``[min_cutoff_hz, max_cutoff_hz]`` (``loop.cutoff_hz`` is not used):
    a 241-point log scan, then bounded Brent around the best point.

    Returns
    -------
    cutoff_hz, spectral_abscissa_rad_s : float
    """
    lo = positive("min_cutoff_hz", min_cutoff_hz)
    hi = positive("max_cutoff_hz", max_cutoff_hz)
    if not lo < hi:
        raise ValueError(f"min_cutoff_hz must be < max_cutoff_hz ({hi!r}), got {lo!r}")

    def abscissa(f):
        return spectral_abscissa_rad_s(dataclasses.replace(loop, cutoff_hz=float(f)))

    return _refined_minimum(abscissa, np.logspace(math.log10(lo), math.log10(hi), 241), log=True)


def integral_gain_margin(loop: Pi2Loop) -> float:
    """Sec. 4.4's new integral stability margin: smallest ``k_i`` at which the loop goes unstable.

    ``loop.k_i`` is not used. ``k_i`` is scanned on a log grid from 1e-4 to 1e4 times the
    eq. (13) limit ``k_i*``; the first stable-to-unstable step is refined by Brent on the
    spectral abscissa. Returns 0 if the loop is unstable already at the smallest ``k_i``,
    inf if it never goes unstable in the scan.
    """
    reference = integral_gain_limit(loop.zeta, loop.omega0_rad_s, loop.beta0)
    grid = reference * np.logspace(-4.0, 4.0, 321)

    def abscissa(k_i):
        return spectral_abscissa_rad_s(dataclasses.replace(loop, k_i=float(k_i)))

    values = np.array([abscissa(k) for k in grid])
    unstable = np.nonzero(values >= 0.0)[0]
    if unstable.size == 0:
        return math.inf
    i = unstable[0]
    if i == 0:
        return 0.0
    return optimize.brentq(abscissa, grid[i - 1], grid[i], xtol=1e-12, rtol=1e-12)


def optimal_integral_gain(loop: Pi2Loop, *, k_i_max, frequency_hz) -> float:
    """Sec. 4.4 / eq. (14): ``argmin over k_i in (0, k_i_max]`` of :func:`flatness_objective`.

    ``loop.k_i`` is not used; ``loop.k_ii`` is held (one row of Fig. 3). A 64-point linear
    scan of ``(0, k_i_max]``, then bounded Brent around the best point. ValueError if no
    ``k_i`` in the interval gives a stable loop.
    """
    k_i_max = positive("k_i_max", k_i_max)

    def objective(k_i):
        return flatness_objective(dataclasses.replace(loop, k_i=float(k_i)), frequency_hz)

    best, value = _refined_minimum(objective, np.linspace(k_i_max / 64, k_i_max, 64), log=False)
    if not math.isfinite(value):
        raise ValueError(f"no k_i in (0, {k_i_max!r}] gives a stable loop")
    return best


@dataclasses.dataclass(frozen=True)
class Pi2Analysis:
    """Result of :func:`analyze`; gains in the units of :class:`Pi2Loop`.

    Attributes
    ----------
    nyquist_hz : float
        ``0.5 / sample_time_s``, the nominal filter cut-off (Sec. 2.2).
    k_p_star, k_i_star : float
        Eq. (12) (with ``sensor_cutoff_hz``) and eq. (13).
    optimal_cutoff_hz, optimal_spectral_abscissa_rad_s : float
        The Sec. 4.4 cut-off minimising the largest eigenvalue real part for the PI loop
        ``(k_p, k_i*)``, and that real part.
    k_i_margin : float
        Integral stability margin at ``optimal_cutoff_hz`` (paper: about 14.8 k_i*).
    k_i_optimal : float
        Eq. (14) minimiser on ``(0, k_i_margin]`` at ``optimal_cutoff_hz`` (paper: 7.5 k_i*).
    pi_loop, pi_margins : Pi2Loop, Margins
        The optimally tuned PI loop ``(optimal_cutoff_hz, k_p, k_i_optimal)`` and its margins.
    pi2_loop, pi2_margins : Pi2Loop, Margins
        The PI² loop at ``optimal_cutoff_hz`` with the requested ``(k_i, k_ii)``.
    nominal_loop, nominal_margins : Pi2Loop, Margins
        The PI² loop with the filters at ``nyquist_hz`` and the nominal ``(k_i, k_ii)``.
    bandwidth_nominal_hz, bandwidth_optimal_hz : float
        :func:`bandwidth_hz` of ``nominal_loop`` and ``pi2_loop`` (the Fig. 4 / Sec. 5 tunings).
    objective_frequencies_hz : numpy.ndarray
        The eq. (14) grid used.
    """

    nyquist_hz: float
    k_p_star: float
    k_i_star: float
    optimal_cutoff_hz: float
    optimal_spectral_abscissa_rad_s: float
    k_i_margin: float
    k_i_optimal: float
    pi_loop: Pi2Loop
    pi_margins: Margins
    pi2_loop: Pi2Loop
    pi2_margins: Margins
    nominal_loop: Pi2Loop
    nominal_margins: Margins
    bandwidth_nominal_hz: float
    bandwidth_optimal_hz: float
    objective_frequencies_hz: np.ndarray = dataclasses.field(repr=False, compare=False)

    @property
    def gain_margin_db(self) -> float:
        """Gain margin of the optimally tuned PI loop (paper: ΔK = 5.93 dB)."""
        return self.pi_margins.gain_margin_db

    @property
    def phase_margin_deg(self) -> float:
        """Phase margin of the optimally tuned PI loop (paper: Ψ = 57.2°)."""
        return self.pi_margins.phase_margin_deg


def analyze(zeta, omega0_rad_s, beta0, *, sample_time_s=20e-6, k_p=0.1, sensor_cutoff_hz=100e3,
            pi2_k_i_ratio=8.4, pi2_k_ii=5.7e6, nominal_k_i_ratio=0.6, nominal_k_ii=1e5,
            sensor_in_loop=False, zoh_in_loop=False) -> Pi2Analysis:
    """The Sec. 4 analysis of a stage of eq. (1): gain limits, optimal filter cut-off, tuning.

    Parameters
    ----------
    zeta, omega0_rad_s, beta0 : float
        Stage of eq. (1) (Table 1: 0.0139, 2π·781 rad/s, 2.36e6 µm/(V s²)).
    sample_time_s : float
        Controller sampling period τ_s; sets ``f_n = 0.5 / τ_s``, the nominal cut-off, the
        upper end of the cut-off search and of the eq. (14) grid.
    k_p : float
        Absolute proportional gain in V/µm used throughout Sec. 4.4 (paper: 0.1).
    sensor_cutoff_hz : float
        Sensor bandwidth of eq. (11), used for ``k_p*`` of eq. (12).
    pi2_k_i_ratio, pi2_k_ii : float
        PI² gains at the optimal cut-off as ``k_i / k_i*`` and absolute ``k_ii``
        (paper: 8.4 and 5.7e6).
    nominal_k_i_ratio, nominal_k_ii : float
        PI² gains with the filters at ``f_n`` (paper: 0.60 and 1e5).
    sensor_in_loop : bool
        Also put the eq. (11) sensor in the feedback path (the paper does not).
    zoh_in_loop : bool
        Also put a ZOH delay ``τ_s / 2`` (first-order Padé) ahead of W_rc (the paper does not).

    Returns
    -------
    Pi2Analysis

    Raises
    ------
    ValueError
        If a number is not finite or not > 0, ``zeta`` is outside (0, 1), a flag is not a
        bool, or no stable ``k_i`` exists at the optimal cut-off.
    """
    zeta = _zeta("zeta", zeta)
    omega0_rad_s = positive("omega0_rad_s", omega0_rad_s)
    beta0 = positive("beta0", beta0)
    sample_time_s = positive("sample_time_s", sample_time_s)
    k_p = positive("k_p", k_p)
    sensor_cutoff_hz = positive("sensor_cutoff_hz", sensor_cutoff_hz)
    pi2_k_i_ratio = positive("pi2_k_i_ratio", pi2_k_i_ratio)
    pi2_k_ii = positive("pi2_k_ii", pi2_k_ii)
    nominal_k_i_ratio = positive("nominal_k_i_ratio", nominal_k_i_ratio)
    nominal_k_ii = positive("nominal_k_ii", nominal_k_ii)
    for name, flag in (("sensor_in_loop", sensor_in_loop), ("zoh_in_loop", zoh_in_loop)):
        if not isinstance(flag, bool):
            raise ValueError(f"{name} must be a bool, got {flag!r}")

    nyquist_hz = 0.5 / sample_time_s
    k_i_star = integral_gain_limit(zeta, omega0_rad_s, beta0)
    base = Pi2Loop(zeta, omega0_rad_s, beta0, nyquist_hz, k_p, k_i_star,
                   sensor_cutoff_hz=sensor_cutoff_hz if sensor_in_loop else None,
                   delay_s=sample_time_s / 2.0 if zoh_in_loop else 0.0)
    cutoff_hz, abscissa = optimal_cutoff_hz(base, max_cutoff_hz=nyquist_hz)
    at_optimum = dataclasses.replace(base, cutoff_hz=cutoff_hz)
    k_i_margin = integral_gain_margin(at_optimum)
    grid_hz = objective_frequencies_hz(nyquist_hz)
    k_i_optimal = optimal_integral_gain(at_optimum, k_i_max=k_i_margin, frequency_hz=grid_hz)
    pi_loop = dataclasses.replace(at_optimum, k_i=k_i_optimal)
    pi2_loop = dataclasses.replace(at_optimum, k_i=pi2_k_i_ratio * k_i_star, k_ii=pi2_k_ii)
    nominal_loop = dataclasses.replace(base, k_i=nominal_k_i_ratio * k_i_star, k_ii=nominal_k_ii)
    return Pi2Analysis(
        nyquist_hz=nyquist_hz,
        k_p_star=proportional_gain_limit(zeta, omega0_rad_s, beta0, sensor_cutoff_hz),
        k_i_star=k_i_star,
        optimal_cutoff_hz=cutoff_hz,
        optimal_spectral_abscissa_rad_s=abscissa,
        k_i_margin=k_i_margin,
        k_i_optimal=k_i_optimal,
        pi_loop=pi_loop,
        pi_margins=margins(pi_loop),
        pi2_loop=pi2_loop,
        pi2_margins=margins(pi2_loop),
        nominal_loop=nominal_loop,
        nominal_margins=margins(nominal_loop),
        bandwidth_nominal_hz=bandwidth_hz(nominal_loop),
        bandwidth_optimal_hz=bandwidth_hz(pi2_loop),
        objective_frequencies_hz=grid_hz,
    )
