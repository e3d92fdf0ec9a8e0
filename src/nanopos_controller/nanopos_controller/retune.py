"""Automatic retuning from an estimate: bounds, the scheme's tuning rule, the stability check.

``decide`` is the whole decision the controller node takes for one converged estimate; it is
pure so that scripts (Fig. 6c, Table III) take the same decisions as the node. A tuning is
accepted only if the estimate is finite and within the configured bounds, the scheme's rule
gives finite gains, and the loop predicted from the estimate passes ``stability``'s check.

Rules: ``irc`` is eq. 16 of seed 000; ``pi2`` is the Sec. 4 tuning of seed 003 recomputed for
the estimate and the rig's filters (see :func:`pi2_loop_for`). Seed 001: ``anf`` centres the
notch of eq. 2 on the estimated resonance, with the PI gains and the notch's width fixed by
design (``notch.SEED001_ANF_DESIGN``); ``ppf`` tunes the PPF filter to the estimate (``omega_f
= omega_n``, ``gamma`` a fixed fraction of the inverse static gain ``omega_n**2 / sigma**2``,
``ppf.SEED001_DESIGN``). ``notch`` is the fixed notch: its rule designs it for the mode it is
given (``notch.SEED001_NF_DESIGN``, for an initial tuning such as a scenario's ``tune_for``),
but ``decide`` never retunes it: every estimate is refused with the reason ``fixed notch``.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Any, Mapping

import numpy as np

from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ

from . import conditional_pi2, irc, notch, pi2, ppf
from .kernels import get_law
from .stability import DEFAULT_MIN_MODULUS_MARGIN, check_closed_loop

__all__ = ["RigContext", "EstimateBounds", "Decision", "tuning_rule", "decide", "RULES",
           "FIXED_SCHEMES", "Retuner", "pi2_loop_for", "PI2_K_P_RATIO", "PI2_K_II_RATIO",
           "PI2_SENSOR_CUTOFF_HZ"]


@dataclasses.dataclass(frozen=True)
class RigContext:
    """What a tuning rule and the stability check need to know of the rig.

    Cut-offs of 0 mean no filter. ``beta_k_v`` is ``β_K`` of seed 003, eq. (5), for the
    ``pi2`` rule (2 V, the value of ``scripts/reproduce_seed003_windup.py``).
    """

    sample_time_s: float = 1.0 / DEFAULT_SAMPLE_RATE_HZ
    dac_min_v: float = -10.0
    dac_max_v: float = 10.0
    reconstruction_cutoff_hz: float = 0.0
    anti_aliasing_cutoff_hz: float = 0.0
    min_modulus_margin: float = DEFAULT_MIN_MODULUS_MARGIN
    beta_k_v: float = 2.0

    @classmethod
    def from_rig(cls, values: Mapping[str, Any]) -> "RigContext":
        """The context of a rig from parameters named as the rig's (``sample_rate_hz``,
        ``dac_min_v``, ``dac_max_v``, ``reconstruction_cutoff_hz``, ``anti_aliasing_cutoff_hz``)
        and, when present, the controller's ``min_modulus_margin`` and ``beta_k_v``; a missing
        key takes the default above. The one place these are derived from parameters."""
        default = cls()
        return cls(**{field.name: float(values.get(field.name, getattr(default, field.name)))
                      for field in dataclasses.fields(cls) if field.name != "sample_time_s"},
                   sample_time_s=1.0 / float(values.get("sample_rate_hz",
                                                        DEFAULT_SAMPLE_RATE_HZ)))


@dataclasses.dataclass(frozen=True)
class EstimateBounds:
    """Estimates outside these are refused before any rule runs."""

    min_frequency_hz: float = 50.0
    max_frequency_hz: float = 5000.0
    min_zeta: float = 1e-4
    max_zeta: float = 0.3
    min_sigma: float = 1.0
    max_sigma: float = 1e5

    def check(self, omega_n_rad_s: float, zeta: float, sigma: float) -> str:
        """Empty when the estimate is acceptable, else the reason it is not."""
        values = {"omega_n_rad_s": omega_n_rad_s, "zeta": zeta, "sigma": sigma}
        for name, value in values.items():
            if not math.isfinite(value):
                return f"estimate refused: {name} = {value} is not finite"
        f_hz = omega_n_rad_s / (2 * math.pi)
        if not self.min_frequency_hz <= f_hz <= self.max_frequency_hz:
            return (f"estimate refused: f1 = {f_hz:.1f} Hz outside "
                    f"[{self.min_frequency_hz:g}, {self.max_frequency_hz:g}] Hz")
        if not self.min_zeta <= zeta <= self.max_zeta:
            return (f"estimate refused: zeta = {zeta:.4g} outside "
                    f"[{self.min_zeta:g}, {self.max_zeta:g}]")
        if not self.min_sigma <= sigma <= self.max_sigma:
            return (f"estimate refused: sigma = {sigma:.4g} outside "
                    f"[{self.min_sigma:g}, {self.max_sigma:g}]")
        return ""


def _irc_rule(omega_n_rad_s, zeta, sigma, rig: RigContext) -> np.ndarray:
    return irc.tune_irc(omega_n_rad_s, zeta, sigma).params(rig.sample_time_s, rig.dac_min_v,
                                                           rig.dac_max_v)


PI2_SENSOR_CUTOFF_HZ = 100e3
"""The sensor of seed 003, eq. (11) (the ADE 6810 probe, Sec. 4.1) that ``k_p*`` refers to."""

_TABLE_1 = (0.0139, 2.0 * math.pi * 781.0, 2.36e6)  # seed 003: zeta, omega0 (rad/s), beta0

PI2_K_P_RATIO = 0.1 / pi2.proportional_gain_limit(*_TABLE_1, PI2_SENSOR_CUTOFF_HZ)
"""Sec. 4.4's ``k_p = 0.1`` V/µm as a fraction of the Table 1 stage's ``k_p*`` (eq. 12)."""

PI2_K_II_RATIO = 5.7e6 * _TABLE_1[2] / _TABLE_1[1] ** 2 / (2.0 * math.pi * 850.0) ** 2
"""Sec. 4.4's ``k_ii = 5.7e6`` with the filters at 850 Hz (Fig. 3) as ``k_ii K_d / ω_c²``,
``K_d = β0/ω0²`` of Table 1: 0.0196, so the double integral's loop gain ``k_ii K_d / ω²`` is 1
at 0.14 ``ω_c``."""

_MARGIN_SCAN = np.logspace(-2.0, 3.0, 31)  # k_i / k_i*, steps of 47 %


def _integral_gain_margin(loop: pi2.Pi2Loop) -> float:
    """Sec. 4.4's integral margin at ``loop.cutoff_hz``: ``pi2.integral_gain_margin`` on a
    31-point scan of 1e-2 to 1e3 times ``k_i*`` (its 321 points take 30 ms, most of the
    rule's budget), the first stable-to-unstable step refined by Brent; 0 or inf as there."""
    k_i_star = pi2.integral_gain_limit(loop.zeta, loop.omega0_rad_s, loop.beta0)

    def abscissa(k_i):
        return pi2.spectral_abscissa_rad_s(dataclasses.replace(loop, k_i=float(k_i)))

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
                 sample_time_s: float) -> pi2.Pi2Loop:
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
        PI loop ``(k_p, k_i*)``, searched up to the Nyquist frequency (about 20 ms more).
    sample_time_s : float
        Sets the Nyquist frequency, the upper end of the eq. (14) grid.

    Returns
    -------
    pi2.Pi2Loop

    Raises
    ------
    ValueError
        If the estimate is not a valid stage (``pi2.Pi2Loop``), the PI loop has no finite
        integral margin, or no ``k_i`` in it gives a stable PI² loop.
    """
    beta0 = sigma * sigma
    k_d = beta0 / omega_n_rad_s**2
    k_i_star = pi2.integral_gain_limit(zeta, omega_n_rad_s, beta0)
    k_p = PI2_K_P_RATIO * pi2.proportional_gain_limit(zeta, omega_n_rad_s, beta0,
                                                      PI2_SENSOR_CUTOFF_HZ)
    nyquist_hz = 0.5 / sample_time_s
    pi_loop = pi2.Pi2Loop(zeta, omega_n_rad_s, beta0, cutoff_hz or nyquist_hz, k_p, k_i_star)
    if cutoff_hz is None:
        best_hz, _ = pi2.optimal_cutoff_hz(pi_loop, max_cutoff_hz=nyquist_hz)
        pi_loop = dataclasses.replace(pi_loop, cutoff_hz=best_hz)
    k_i_margin = _integral_gain_margin(pi_loop)
    if not 0.0 < k_i_margin < math.inf:
        raise ValueError(f"the PI loop at {pi_loop.cutoff_hz:.1f} Hz has no finite integral "
                         f"margin ({k_i_margin!r})")
    cutoff_rad_s = 2.0 * math.pi * pi_loop.cutoff_hz
    row = dataclasses.replace(pi_loop, k_ii=PI2_K_II_RATIO * cutoff_rad_s**2 / k_d)
    k_i = pi2.optimal_integral_gain(row, k_i_max=k_i_margin,
                                    frequency_hz=pi2.objective_frequencies_hz(nyquist_hz))
    return dataclasses.replace(row, k_i=k_i)


def _pi2_rule(omega_n_rad_s, zeta, sigma, rig: RigContext) -> np.ndarray:
    """The ``pi2`` tuning for the rig's filters (the Sec. 4.4 optimum where it has none)."""
    rc_hz, aa_hz = rig.reconstruction_cutoff_hz, rig.anti_aliasing_cutoff_hz
    if not math.isclose(rc_hz, aa_hz, rel_tol=1e-9):
        raise ValueError(f"pi2 needs equal reconstruction and anti-aliasing cut-offs (seed 003, "
                         f"Sec. 2.2), got {rc_hz:g} and {aa_hz:g} Hz")
    loop = pi2_loop_for(omega_n_rad_s, zeta, sigma, cutoff_hz=rc_hz or None,
                        sample_time_s=rig.sample_time_s)
    return conditional_pi2.params_from_loop(loop, sample_time_s=rig.sample_time_s,
                                            u_min_v=rig.dac_min_v, u_max_v=rig.dac_max_v,
                                            beta_k_v=rig.beta_k_v)


def _anf_rule(omega_n_rad_s, zeta, sigma, rig: RigContext) -> np.ndarray:
    """Seed 001, eq. 2 with ``omega_n`` = the estimate; PI and notch width fixed by design."""
    return notch.SEED001_ANF_DESIGN.params(omega_n_rad_s / (2.0 * math.pi),
                                           sample_time_s=rig.sample_time_s,
                                           u_min_v=rig.dac_min_v, u_max_v=rig.dac_max_v)


def _notch_rule(omega_n_rad_s, zeta, sigma, rig: RigContext) -> np.ndarray:
    """The fixed notch designed at the given mode (an initial tuning; never a retune)."""
    return notch.SEED001_NF_DESIGN.params(omega_n_rad_s / (2.0 * math.pi),
                                          sample_time_s=rig.sample_time_s,
                                          u_min_v=rig.dac_min_v, u_max_v=rig.dac_max_v)


def _ppf_rule(omega_n_rad_s, zeta, sigma, rig: RigContext) -> np.ndarray:
    """PPF on the estimated mode (``ppf.PpfDesign``); PI gains fixed by design."""
    return ppf.SEED001_DESIGN.params(omega_n_rad_s, sigma, sample_time_s=rig.sample_time_s,
                                     u_min_v=rig.dac_min_v, u_max_v=rig.dac_max_v)


# scheme -> rule(omega_n_rad_s, zeta, sigma, rig) -> parameter vector in the law's order
RULES = {"irc": _irc_rule, "pi2": _pi2_rule, "anf": _anf_rule, "notch": _notch_rule,
         "ppf": _ppf_rule}

FIXED_SCHEMES = {"notch": "fixed notch: the notch law keeps its designed centre and is not "
                          "retuned from estimates (scheme anf follows them)"}
"""Schemes whose rule gives an initial tuning only: ``decide`` refuses to retune them."""


def tuning_rule(scheme: str):
    try:
        return RULES[scheme]
    except KeyError:
        raise ValueError(f"scheme must be one of {sorted(RULES)}, got {scheme!r}") from None


@dataclasses.dataclass(frozen=True)
class Decision:
    accepted: bool
    reason: str
    names: tuple[str, ...] = ()
    values: tuple[float, ...] = ()
    modulus_margin: float = math.nan


def decide(scheme: str, omega_n_rad_s: float, zeta: float, sigma: float, *,
           rig: RigContext = RigContext(), bounds: EstimateBounds = EstimateBounds()) -> Decision:
    """The tuning for ``scheme`` from an estimate, accepted or refused with a reason."""
    rule = tuning_rule(scheme)
    if scheme in FIXED_SCHEMES:
        return Decision(False, FIXED_SCHEMES[scheme])
    why = bounds.check(omega_n_rad_s, zeta, sigma)
    if why:
        return Decision(False, why)
    try:
        params = rule(omega_n_rad_s, zeta, sigma, rig)
    except ValueError as err:
        return Decision(False, f"no tuning: {err}")
    names = get_law(scheme).param_names
    verdict = check_closed_loop(scheme, params, omega_n_rad_s, zeta, sigma,
                                sample_time_s=rig.sample_time_s,
                                reconstruction_cutoff_hz=rig.reconstruction_cutoff_hz,
                                anti_aliasing_cutoff_hz=rig.anti_aliasing_cutoff_hz,
                                min_modulus_margin=rig.min_modulus_margin)
    values = tuple(float(v) for v in params)
    if not verdict.stable:
        return Decision(False, verdict.reason, names, values, verdict.modulus_margin)
    return Decision(True, f"retuned from f1 {omega_n_rad_s / (2 * math.pi):.1f} Hz, "
                          f"modulus margin {verdict.modulus_margin:.3f}",
                    names, values, verdict.modulus_margin)


class Retuner:
    """The controller node's answer to each converged estimate, without ROS: ``auto_retune``,
    a rate limit in simulation time between accepted retunes, then ``decide``."""

    def __init__(self, scheme: str, *, auto_retune: bool = True,
                 min_retune_interval_s: float = 0.0, rig: RigContext = RigContext(),
                 bounds: EstimateBounds = EstimateBounds(), retune_from_mode: str = "any"):
        self.configure(scheme, auto_retune=auto_retune,
                       min_retune_interval_s=min_retune_interval_s, rig=rig, bounds=bounds,
                       retune_from_mode=retune_from_mode)
        self.last_accepted_s = -math.inf

    def configure(self, scheme: str, *, auto_retune: bool, min_retune_interval_s: float,
                  rig: RigContext, bounds: EstimateBounds, retune_from_mode: str = "any") -> None:
        tuning_rule(scheme)
        if retune_from_mode not in ("any", "identification"):
            raise ValueError(f"retune_from_mode must be any or identification, got "
                             f"{retune_from_mode!r}")
        self.retune_from_mode = retune_from_mode
        self.scheme, self.auto_retune = scheme, auto_retune
        self.min_retune_interval_s, self.rig, self.bounds = min_retune_interval_s, rig, bounds

    def answer(self, omega_n_rad_s: float, zeta: float, sigma: float, time_s: float, *,
               mode: int = 0) -> Decision:
        """The decision for a converged estimate available at simulation time ``time_s``, made
        from a block run in ``mode`` (0 closed loop, 1 open-loop identification)."""
        if not self.auto_retune:
            return Decision(False, "auto_retune is off")
        if self.retune_from_mode == "identification" and mode != 1:
            return Decision(False, "estimate made in closed loop; retune_from_mode is "
                                   "identification (seed 001: closed-loop identification fails)")
        since_s = time_s - self.last_accepted_s
        if since_s < self.min_retune_interval_s - 1e-9:   # block times carry rounding
            return Decision(False, f"rate limit: last retune {since_s:.4f} s ago "
                                   f"(min_retune_interval_s {self.min_retune_interval_s:g})")
        decision = decide(self.scheme, omega_n_rad_s, zeta, sigma, rig=self.rig,
                          bounds=self.bounds)
        if decision.accepted:
            self.last_accepted_s = time_s
        return decision
