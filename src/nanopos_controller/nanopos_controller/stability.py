"""Closed-loop stability check of a tuning before the rig applies it.

The check predicts the loop the rig will run: the law's exact per-sample arithmetic (a discrete
linear state space, valid while the output does not saturate) closed around the stage model
and the DAQ filters, discretised exactly for the zero-order-held DAC at the rig's sample time
(``nanopos_plant.chain.discretise_chain``: DAC -> W_rc -> gain -> stage -> sensor -> W_aa;
the ADC reading ``y_k`` does not depend on ``u_k``, so the loop has no algebraic part).

Each law's record (``laws.LAWS``) carries its ``linear_model``, a function
``(params, sample_time_s) -> (A_c, B_c, C_c, D_c)`` with the law's state ``x_k`` and inputs
``[r_k, y_k]``::

    x_{k+1} = A_c x_k + B_c [r_k, y_k],     u_k = C_c x_k + D_c [r_k, y_k]

that raises ``ValueError`` with a reason when the tuning cannot run at that sample time;
``CONTROLLER_MODELS`` is the view of them by scheme. :func:`closed_loop` closes one around the
stage and the DAQ chain.

The margin
----------
A tuning is accepted when the predicted closed loop is stable (spectral radius of its discrete
state matrix below 1) *and* its modulus margin is at least ``min_modulus_margin``: with the
loop broken at the actuator, ``L(z) = -K_y(z) P(z)`` (``K_y`` the law from ``y`` to ``u``,
``P`` the chain from ``u`` to ``y``),

    s_m = min over 0 < theta <= pi of |1 + L(e^{j theta})| = 1 / ||S||_inf

The default 0.1 is half of what eq. 16 of seed 000 itself delivers (0.18-0.19 for the modes of
Table I); ``docs/irc.md`` has the reading, what it bounds and the measured verdicts.

Inputs about what is checked (scheme, tuning, estimate) that are invalid give a refusal with a
reason; invalid settings of the check itself (sample time, filter cut-offs, margin) raise
``ValueError``.
"""
from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from nanopos_common.checks import positive
from nanopos_common.jit import jit
from nanopos_plant.chain import discretise_chain
from nanopos_plant.daq import DaqChain
from nanopos_plant.modal import ModalPlant

from .contract import LinearModel
from .laws import LAWS, get_law
from .rig_context import DEFAULT_MIN_MODULUS_MARGIN

__all__ = ["ControllerModel", "CONTROLLER_MODELS", "DEFAULT_MIN_MODULUS_MARGIN",
           "StabilityVerdict", "ClosedLoop", "closed_loop", "check_closed_loop",
           "check_plant_loop", "warm_up"]

ControllerModel = LinearModel

CONTROLLER_MODELS: dict[str, ControllerModel] = {name: law.linear_model
                                                 for name, law in LAWS.items()}
"""Scheme name -> discrete linear model of its kernel (a view of ``laws.LAWS``)."""

_GRID_DECADES = 5  # the log grid spans 1e-5 of Nyquist up to Nyquist
_GRID_POINTS = 4000
_POLE_GRID_HALF_WIDTHS = 30.0  # local grid around each pole: +-30 decay widths
_POLE_GRID_POINTS = 121
_LOCAL_GRID_POINTS = 401   # refinement without a modal form (see check_plant_loop)
_BASE_GRID = np.pi * np.logspace(-_GRID_DECADES, 0, _GRID_POINTS)
_POLE_GRID_OFFSETS = np.linspace(-_POLE_GRID_HALF_WIDTHS, _POLE_GRID_HALF_WIDTHS,
                                 _POLE_GRID_POINTS)


@dataclasses.dataclass(frozen=True)
class StabilityVerdict:
    """Whether a tuning may be applied, the predicted loop's margins, and why.

    ``spectral_radius`` is the largest closed-loop pole magnitude (``< 1`` is stable),
    ``modulus_margin`` is ``min |1 + L|`` at the actuator and ``modulus_margin_hz`` the
    frequency where the Nyquist curve comes closest to -1. For an unstable prediction the
    margin is 0 and the frequency that of the largest pole; all three are NaN when the tuning
    was refused before a loop could be formed.
    """

    stable: bool
    spectral_radius: float
    modulus_margin: float
    modulus_margin_hz: float
    reason: str


def _refused(reason: str) -> StabilityVerdict:
    return StabilityVerdict(False, math.nan, math.nan, math.nan, reason)


def _check_settings(sample_time_s: float, min_modulus_margin: float) -> None:
    positive("sample_time_s", sample_time_s)
    if positive("min_modulus_margin", min_modulus_margin, allow_zero=True) > 1.0:
        raise ValueError(f"min_modulus_margin must be in [0, 1], got {min_modulus_margin!r}")


_MAX_EIGENVECTOR_CONDITION = 1e8  # above it the modal form loses digits: solve per frequency


def _frequency_response(a, b, c, d, unit_points):
    """``c (z I - a)^{-1} b + d`` at each unit point ``z = e^{j theta}`` (``b`` a column): the
    loop's response where ``a`` has no modal form."""
    a = np.asarray(a, dtype=float)
    if a.shape[0] == 0:
        return np.full(unit_points.shape, complex(d))
    return _solved_response(a, np.asarray(b, dtype=float), np.asarray(c, dtype=float),
                            complex(d), np.asarray(unit_points, dtype=np.complex128))


@jit
def _solved_response(a, b, c, d, unit_points):
    """``c (z I - a)^{-1} b + d`` at each unit point ``z``, one Gaussian elimination with
    partial pivoting per frequency; compiled (a quarter of the time of one batched LAPACK
    solve over the grid for PPF's 6-state law, docs/performance.md)."""
    n = a.shape[0]
    out = np.empty(unit_points.size, dtype=np.complex128)
    m = np.empty((n, n), dtype=np.complex128)
    x = np.empty(n, dtype=np.complex128)
    for k in range(unit_points.size):
        z = unit_points[k]
        for i in range(n):
            for j in range(n):
                m[i, j] = -a[i, j]
            m[i, i] += z
            x[i] = b[i]
        for col in range(n):
            pivot_row, largest = col, abs(m[col, col])
            for row in range(col + 1, n):
                if abs(m[row, col]) > largest:
                    pivot_row, largest = row, abs(m[row, col])
            if pivot_row != col:
                for j in range(n):
                    m[col, j], m[pivot_row, j] = m[pivot_row, j], m[col, j]
                x[col], x[pivot_row] = x[pivot_row], x[col]
            for row in range(col + 1, n):
                factor = m[row, col] / m[col, col]
                for j in range(col + 1, n):
                    m[row, j] -= factor * m[col, j]
                x[row] -= factor * x[col]
        total = d
        for i in range(n - 1, -1, -1):
            value = x[i]
            for j in range(i + 1, n):
                value -= m[i, j] * x[j]
            x[i] = value / m[i, i]
            total += c[i] * x[i]
        out[k] = total
    return out


def _modal_form(a, b, c, d):
    """``(poles, form)``: the eigenvalues of ``a``, and ``(poles, residues, offset)`` of
    ``theta -> c (e^{j theta} I - a)^{-1} b + d`` or None.

    ``a`` is diagonalised once, ``a = V diag(p) V^{-1}``, and the response is the sum of its
    modal terms ``r_i / (z - p_i)`` with ``r = (c V) * (V^{-1} b)``: a few operations per
    frequency instead of an ``n x n`` solve at each of the grid's ~4500 points and at every
    step of the refinement. A nearly defective ``a`` (eigenvector condition above 1e8) has no
    modal form (None): its response is then solved per frequency. The eigenvalues are the
    open loop's poles for the grid either way (LAPACK's with and without the eigenvectors
    were the same, bit for bit, for the 4080 matrices of docs/performance.md)."""
    if a.shape[0] == 0:
        poles = np.zeros(0, dtype=complex)
        return poles, (poles, np.zeros(0, dtype=complex), complex(d))
    poles, vectors = np.linalg.eig(a)
    poles = np.ascontiguousarray(poles, dtype=complex)
    singular_values = np.linalg.svd(vectors, compute_uv=False)    # np.linalg.cond's 2-norm
    with np.errstate(divide="ignore", invalid="ignore"):
        condition = singular_values[0] / singular_values[-1]
    if not condition < _MAX_EIGENVECTOR_CONDITION:
        return poles, None
    residues = np.ascontiguousarray((c @ vectors) * np.linalg.solve(vectors, b.astype(complex)))
    return poles, (poles, residues, complex(d))


@jit
def _modal_term(z, pole, residue):
    """``residue / (z - pole)`` as ``residue conj(w) / |w|^2``, ``w = z - pole``: the division
    written out, so that the grid's loop over points compiles to vector instructions
    (numba's complex division branches per point)."""
    wr, wi = z.real - pole.real, z.imag - pole.imag
    inverse = 1.0 / (wr * wr + wi * wi)
    return complex((residue.real * wr + residue.imag * wi) * inverse,
                   (residue.imag * wr - residue.real * wi) * inverse)


@jit
def _modal_response(z, poles, residues, offset):
    """``sum_i r_i / (z - p_i) + offset`` at one point ``z``, the terms added in pole order."""
    total = offset
    for i in range(poles.size):
        total += _modal_term(z, poles[i], residues[i])
    return total


@jit
def _difference(response):
    """``|1 - response|`` as the square root of the sum of squares (``abs`` calls ``hypot``,
    which does not vectorise)."""
    real, imag = 1.0 - response.real, -response.imag
    return math.sqrt(real * real + imag * imag)


@jit
def _unit_point(theta):
    """``e^{j theta}`` as ``cos`` and ``sin``: the one place the check computes it, so that a
    point kept with the base grid equals one computed anew."""
    return complex(math.cos(theta), math.sin(theta))


@jit
def _unit_points(theta):
    """``_unit_point`` of each ``theta``."""
    out = np.empty(theta.size, dtype=np.complex128)
    for k in range(theta.size):
        out[k] = _unit_point(theta[k])
    return out


@jit
def _modal_difference(z, law_poles, law_residues, law_offset, plant_poles, plant_residues,
                      plant_offset):
    """``|1 - K_y(z) P(z)|`` at one unit point ``z``, both in modal form."""
    return _difference(_modal_response(z, law_poles, law_residues, law_offset)
                       * _modal_response(z, plant_poles, plant_residues, plant_offset))


@jit
def _modal_responses(unit_points, poles, residues, offset):
    """``_modal_response`` at each unit point, pole by pole over all the points (each point's
    terms are added in the same order as ``_modal_response`` adds them: equal bit for bit)."""
    out = np.full(unit_points.size, offset)
    for i in range(poles.size):
        pole, residue = poles[i], residues[i]
        for k in range(unit_points.size):
            out[k] += _modal_term(unit_points[k], pole, residue)
    return out


@jit
def _modal_return_difference(unit_points, law_poles, law_residues, law_offset, plant_poles,
                             plant_residues, plant_offset):
    """``_modal_difference`` at each unit point (equal to it bit for bit); compiled, its loops
    over the points vectorised (docs/performance.md)."""
    law = _modal_responses(unit_points, law_poles, law_residues, law_offset)
    plant = _modal_responses(unit_points, plant_poles, plant_residues, plant_offset)
    out = np.empty(unit_points.size)
    for k in range(unit_points.size):
        out[k] = _difference(law[k] * plant[k])
    return out


@jit
def _golden_minimum(lo, hi, xatol, law_poles, law_residues, law_offset, plant_poles,
                    plant_residues, plant_offset):
    """``(theta, |1 - K_y P|)`` at the smallest return difference on ``[lo, hi]``, by
    golden-section search to ``xatol`` (the bracket is the grid minimum's two neighbours, so
    it holds one minimum)."""
    forms = (law_poles, law_residues, law_offset, plant_poles, plant_residues, plant_offset)
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = lo, hi
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc = _modal_difference(_unit_point(c), *forms)
    fd = _modal_difference(_unit_point(d), *forms)
    while b - a > xatol:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = _modal_difference(_unit_point(c), *forms)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = _modal_difference(_unit_point(d), *forms)
    return (c, fc) if fc < fd else (d, fd)


def warm_up() -> None:
    """Compile (or load from numba's cache) the check's compiled part, so that the first
    decision does not pay for it."""
    form = (np.zeros(1, dtype=complex), np.ones(1, dtype=complex), 0j)
    _modal_return_difference(np.ones(2, dtype=complex), *form, *form)
    _golden_minimum(0.5, 1.0, 1e-3, *form, *form)
    _frequency_grid(np.array([0.5 + 0.5j]))
    _frequency_response(np.eye(2) * 0.5, np.ones(2), np.ones(2), 0.0, np.ones(2, dtype=complex))


@functools.cache
def _base_unit_points() -> np.ndarray:
    """``e^{j theta}`` of the base grid, computed once: a third of the return difference's
    cost was its ``cos`` and ``sin``."""
    return _unit_points(_BASE_GRID)


def _frequency_grid(poles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A log grid over ``(0, pi]`` refined around every lightly damped pole's angle, and its
    unit points ``e^{j theta}`` (``_unit_points`` of it, the base grid's cached)."""
    return _grid_around(np.ascontiguousarray(poles, dtype=complex), _BASE_GRID,
                        _base_unit_points(), _POLE_GRID_OFFSETS)


@jit
def _grid_around(poles, base, base_points, offsets):
    """The sorted distinct points of ``base`` (sorted, within ``(0, pi]``, with its unit points
    ``base_points``) and, for each pole at an angle in ``(0, pi)``, of ``angle + width *
    offsets`` (``width`` the pole's decay per sample) within ``(0, pi]``, once for poles of
    the same angle and magnitude (a conjugate pair, a repeated pole): the poles' points
    sorted together, then merged into the base's; and the unit points of the merged grid."""
    refined = np.empty(poles.size * offsets.size)
    angles, magnitudes = np.empty(poles.size), np.empty(poles.size)
    n = kept = 0
    for pole in poles:
        angle, magnitude = abs(np.angle(pole)), abs(pole)
        if not (0.0 < angle < np.pi and magnitude > 0.0):
            continue
        if np.any((angles[:kept] == angle) & (magnitudes[:kept] == magnitude)):
            continue      # a conjugate (or a repeated pole) gives the same points again
        angles[kept], magnitudes[kept] = angle, magnitude
        kept += 1
        width = max(-math.log(magnitude), 1e-9)
        refined[n:n + offsets.size] = angle + width * offsets
        n += offsets.size
    refined = np.sort(refined[:n])
    refined = refined[(refined > 0.0) & (refined <= np.pi)]
    return _merge_distinct(base, base_points, refined, _unit_points(refined))


@jit
def _merge_distinct(left, left_points, right, right_points):
    """The sorted distinct values of two sorted arrays, and the points that go with them."""
    out = np.empty(left.size + right.size)
    points = np.empty(left.size + right.size, dtype=np.complex128)
    i = j = n = 0
    while i < left.size or j < right.size:
        if j == right.size or (i < left.size and left[i] <= right[j]):
            value, point = left[i], left_points[i]
            i += 1
        else:
            value, point = right[j], right_points[j]
            j += 1
        if n == 0 or value != out[n - 1]:
            out[n], points[n] = value, point
            n += 1
    return out[:n], points[:n]


@dataclasses.dataclass(frozen=True)
class ClosedLoop:
    """The rig's discrete loop from the reference to the ADC reading, state ``[x, x_c]`` (the
    chain's, then the law's)::

        [x, x_c]_{k+1} = a [x, x_c]_k + b r_k,        y_k = c [x, x_c]_k
    """

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray


def _close(chain, a_c, b_c, c_c, d_c) -> ClosedLoop:
    """The law ``(a_c, b_c, c_c, d_c)`` closed around the discretised ``chain``
    (``y_k = c x_k`` does not depend on ``u_k``, so there is no algebraic loop)."""
    a, b_u, c = chain.a, chain.b_u[:, None], chain.c[None, :]
    n, n_c = a.shape[0], a_c.shape[0]
    a_cl = np.zeros((n + n_c, n + n_c))
    a_cl[:n, :n] = a + d_c[1] * b_u @ c
    a_cl[:n, n:] = b_u @ c_c[None, :]
    a_cl[n:, :n] = b_c[:, 1:2] @ c
    a_cl[n:, n:] = a_c
    return ClosedLoop(a_cl, np.concatenate([chain.b_u * d_c[0], b_c[:, 0]]),
                      np.concatenate([chain.c, np.zeros(n_c)]))


def closed_loop(scheme: str, params, plant: ModalPlant, daq: DaqChain, *,
                sample_time_s: float) -> ClosedLoop:
    """The discrete loop the rig runs with law ``scheme`` at ``params`` around ``plant`` and
    ``daq`` (exact ZOH chain, the law's linear model), valid while nothing saturates.

    Parameters
    ----------
    scheme, params
        The law and its parameter vector.
    plant, daq
        The stage and DAQ chain (converter ranges and quantisation do not enter).
    sample_time_s
        The rig's sample time.

    Returns
    -------
    ClosedLoop
        ``(a, b, c)`` from ``r_k`` to ``y_k``; ``a``'s eigenvalues are the loop's poles that
        :func:`check_plant_loop` checks.

    Raises
    ------
    ValueError
        For an unknown scheme, an invalid sample time, or a tuning the law's linear model
        refuses (the reason).
    """
    positive("sample_time_s", sample_time_s)
    daq.check_sample_time(sample_time_s)
    model = get_law(scheme).linear_model(np.asarray(params, dtype=float), sample_time_s)
    return _close(discretise_chain(plant, daq, sample_time_s), *model)


def check_plant_loop(scheme: str, params, plant: ModalPlant, daq: DaqChain, *,
                     sample_time_s: float,
                     min_modulus_margin: float = DEFAULT_MIN_MODULUS_MARGIN) -> StabilityVerdict:
    """Predict the loop of law ``scheme`` with ``params`` around ``plant`` and ``daq``.

    Parameters
    ----------
    scheme
        A law of ``laws.LAWS``.
    params
        The law's parameter vector, in the order of its ``param_names``.
    plant, daq
        The stage and DAQ chain (converter ranges and quantisation do not enter).
    sample_time_s
        The rig's sample time.
    min_modulus_margin
        Smallest accepted ``min |1 + L|``.

    Returns
    -------
    StabilityVerdict
    """
    _check_settings(sample_time_s, min_modulus_margin)
    daq.check_sample_time(sample_time_s)
    if scheme not in CONTROLLER_MODELS:
        return _refused(f"no stability model for scheme {scheme!r} "
                        f"(known: {', '.join(sorted(CONTROLLER_MODELS))})")
    law = get_law(scheme)
    try:
        params = np.asarray(params, dtype=float)
    except (TypeError, ValueError):
        return _refused(f"tuning for {scheme} is not a vector of numbers: {params!r}")
    if params.shape != (len(law.param_names),):
        return _refused(f"tuning for {scheme} needs {len(law.param_names)} values "
                        f"{law.param_names}, got shape {params.shape}")
    bad = [f"{n}={v!r}" for n, v in zip(law.param_names, params.tolist()) if not math.isfinite(v)]
    if bad:
        return _refused(f"tuning for {scheme} has non-finite {', '.join(bad)}")
    try:
        a_c, b_c, c_c, d_c = CONTROLLER_MODELS[scheme](params, sample_time_s)
    except ValueError as err:
        return _refused(f"tuning for {scheme} refused: {err}")

    chain = discretise_chain(plant, daq, sample_time_s)
    a = chain.a
    closed_poles = np.linalg.eigvals(_close(chain, a_c, b_c, c_c, d_c).a)
    spectral_radius = float(np.max(np.abs(closed_poles)))
    if not spectral_radius < 1.0:
        worst = closed_poles[np.argmax(np.abs(closed_poles))]
        worst_hz = abs(float(np.angle(worst))) / (2.0 * math.pi * sample_time_s)
        return StabilityVerdict(False, spectral_radius, 0.0, worst_hz,
                                f"predicted closed loop is unstable: spectral radius "
                                f"{spectral_radius:.6f} >= 1 (pole at {worst_hz:.0f} Hz)")

    plant_poles, plant_form = _modal_form(a, chain.b_u, chain.c, 0.0)
    law_poles, law = _modal_form(a_c, b_c[:, 1], c_c, d_c[1])
    theta, unit_points = _frequency_grid(np.concatenate([plant_poles, law_poles, closed_poles]))
    modal = law is not None and plant_form is not None
    if modal:
        distance = _modal_return_difference(unit_points, *law, *plant_form)
    else:
        distance = np.abs(1.0 - _frequency_response(a_c, b_c[:, 1], c_c, d_c[1], unit_points)
                          * _frequency_response(a, chain.b_u, chain.c, 0.0, unit_points))
    i = int(np.argmin(distance))
    lo, hi = theta[max(i - 1, 0)], theta[min(i + 1, theta.size - 1)]
    best_theta, modulus_margin = float(theta[i]), float(distance[i])
    if modal and hi > lo:
        refined_theta, refined = _golden_minimum(lo, hi, 1e-12 * max(hi, 1.0), *law,
                                                 *plant_form)
        if refined < modulus_margin:
            best_theta, modulus_margin = float(refined_theta), float(refined)
    elif hi > lo:    # no modal form: two rounds of a dense local grid, solved per frequency
        for _ in range(2):
            local = np.linspace(lo, hi, _LOCAL_GRID_POINTS)
            local_points = _unit_points(local)
            local_distance = np.abs(
                1.0 - _frequency_response(a_c, b_c[:, 1], c_c, d_c[1], local_points)
                * _frequency_response(a, chain.b_u, chain.c, 0.0, local_points))
            j = int(np.argmin(local_distance))
            if local_distance[j] < modulus_margin:
                best_theta, modulus_margin = float(local[j]), float(local_distance[j])
            lo, hi = local[max(j - 1, 0)], local[min(j + 1, local.size - 1)]
    margin_hz = best_theta / (2.0 * math.pi * sample_time_s)
    if not math.isfinite(modulus_margin):     # a pole on a grid point: refused, not guessed
        return StabilityVerdict(False, spectral_radius, math.nan, margin_hz,
                                f"modulus margin not computable: the return difference is "
                                f"{modulus_margin} at {margin_hz:.0f} Hz")
    if modulus_margin < min_modulus_margin:
        return StabilityVerdict(False, spectral_radius, modulus_margin, margin_hz,
                                f"modulus margin {modulus_margin:.3f} at {margin_hz:.0f} Hz is "
                                f"below the {min_modulus_margin:g} required (spectral radius "
                                f"{spectral_radius:.6f})")
    return StabilityVerdict(True, spectral_radius, modulus_margin, margin_hz,
                            f"stable: spectral radius {spectral_radius:.6f}, modulus margin "
                            f"{modulus_margin:.3f} at {margin_hz:.0f} Hz")


def check_closed_loop(scheme: str, params, omega_n_rad_s: float, zeta: float, sigma: float, *,
                      sample_time_s: float, reconstruction_cutoff_hz: float = 0.0,
                      anti_aliasing_cutoff_hz: float = 0.0,
                      min_modulus_margin: float = DEFAULT_MIN_MODULUS_MARGIN) -> StabilityVerdict:
    """Check a tuning against the loop predicted from the estimated one-mode model.

    Parameters
    ----------
    scheme, params
        The law and its parameter vector.
    omega_n_rad_s, zeta, sigma
        The one-mode estimate (seed 000, eqs. 1 and 15), from DAC volts to ADC volts.
    sample_time_s
        The rig's sample time.
    reconstruction_cutoff_hz, anti_aliasing_cutoff_hz
        The rig's 2nd-order Butterworth DAQ filters; 0 means absent.
    min_modulus_margin
        Smallest accepted ``min |1 + L|`` at the actuator.

    Returns
    -------
    StabilityVerdict
        ``stable`` False with a reason when the tuning must be refused.
    """
    _check_settings(sample_time_s, min_modulus_margin)
    daq = DaqChain(reconstruction_cutoff_hz=reconstruction_cutoff_hz,
                   anti_aliasing_cutoff_hz=anti_aliasing_cutoff_hz)
    try:
        plant = ModalPlant.from_arrays([omega_n_rad_s], [zeta], [sigma])
    except (TypeError, ValueError) as err:
        return _refused(f"estimate refused: {err}")
    return check_plant_loop(scheme, params, plant, daq, sample_time_s=sample_time_s,
                            min_modulus_margin=min_modulus_margin)
