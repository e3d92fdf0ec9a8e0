"""Automatic retuning from an estimate: bounds, the scheme's tuning rule, the stability check.

``decide`` is the whole decision the controller node takes for one converged estimate; it is
pure so that scripts (Fig. 6c, Table III) take the same decisions as the node. A tuning is
accepted only if the estimate is finite and within the configured bounds, the scheme's rule
gives finite gains, and the loop predicted from the estimate passes ``stability``'s check;
with the rig's ``sigma_tolerance`` the rule designs for the top of the estimate's sigma
interval and the check covers the interval (``tuning_for``, ``check_tuning``).

Each law's record (``laws.LAWS``) carries its rule; ``RULES`` and ``FIXED_SCHEMES`` are views
of them. ``irc`` is eq. 16 of seed 000 (``irc.tuning_rule``); ``pi2`` is the Sec. 4 tuning of
seed 003 recomputed for the estimate and the rig's filters (``pi2_law.pi2_loop_for``). Seed
001: ``anf`` centres the notch of eq. 2 on the estimated resonance, with the PI gains and the
notch's width fixed by design (``notch.SEED001_ANF_DESIGN``); ``ppf`` tunes the PPF filter to
the estimate (``omega_f = omega_n``, ``gamma`` a fixed fraction of the inverse static gain
``omega_n**2 / sigma**2``, ``ppf.SEED001_DESIGN``). ``notch`` is the fixed notch: its rule
designs it for the mode it is given (``notch.SEED001_NF_DESIGN``, for an initial tuning such
as a scenario's ``tune_for``), but ``decide`` never retunes it: every estimate is refused with
the reason ``fixed notch``. ``open_loop`` has no rule.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from .laws import LAWS, get_law
from .pi2_law import PI2_K_II_RATIO, PI2_K_P_RATIO, PI2_SENSOR_CUTOFF_HZ, pi2_loop_for
from .rig_context import RigContext
from .stability import StabilityVerdict, check_closed_loop

# pi2_loop_for and the PI2_* ratios are the pi2 rule's (pi2_law.py), kept importable from here

__all__ = ["RigContext", "EstimateBounds", "Decision", "tuning_rule", "tuning_for", "check_tuning",
           "decide",
           "RULES", "FIXED_SCHEMES", "Retuner", "pi2_loop_for", "PI2_K_P_RATIO", "PI2_K_II_RATIO",
           "PI2_SENSOR_CUTOFF_HZ"]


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


RULES = {name: law.tuning_rule for name, law in LAWS.items() if law.tuning_rule is not None}
"""Scheme -> rule ``(omega_n_rad_s, zeta, sigma, rig) -> parameter vector in the law's order``
(a view of ``laws.LAWS``)."""

FIXED_SCHEMES = {name: law.fixed_reason for name, law in LAWS.items() if law.fixed_reason}
"""Schemes whose rule gives an initial tuning only: ``decide`` refuses to retune them."""


def tuning_rule(scheme: str):
    """The rule of ``scheme``; ``ValueError`` naming the schemes that have one otherwise."""
    try:
        return RULES[scheme]
    except KeyError:
        raise ValueError(f"scheme must be one of {sorted(RULES)}, got {scheme!r}") from None


def tuning_for(scheme: str, omega_n_rad_s: float, zeta: float, sigma: float,
               rig: RigContext) -> np.ndarray:
    """The scheme's rule for an estimate, designed for the top of its sigma interval:
    ``sigma (1 + rig.sigma_tolerance)``.

    Every rule scales its loop gain with the inverse of the estimated static gain, and a loop
    loses its margin as the stage's gain rises above the design's (IRC's feed-through must
    outweigh the stage's static gain: eq. 16 leaves about 2 dB upward, docs/irc.md), while a
    lower gain only slows it. Designing for the largest ``sigma`` the tolerance allows keeps
    the design's margin at that end of ``check_tuning``'s interval. With a tolerance of 0 this
    is the rule itself."""
    return tuning_rule(scheme)(omega_n_rad_s, zeta, sigma * (1.0 + rig.sigma_tolerance), rig)


@dataclasses.dataclass(frozen=True)
class Decision:
    accepted: bool
    reason: str
    names: tuple[str, ...] = ()
    values: tuple[float, ...] = ()
    modulus_margin: float = math.nan


def check_tuning(scheme: str, params, omega_n_rad_s: float, zeta: float, sigma: float,
                 rig: RigContext) -> StabilityVerdict:
    """The stability check of a tuning on the rig: at the estimate and, with
    ``rig.sigma_tolerance``, with ``sigma`` scaled by ``1 - t`` and ``1 + t``; the first
    unstable verdict, else the one of the smallest margin."""
    scales = (1.0,) if rig.sigma_tolerance == 0 else (1.0, 1.0 - rig.sigma_tolerance,
                                                       1.0 + rig.sigma_tolerance)
    worst = None
    for scale in scales:
        verdict = check_closed_loop(scheme, params, omega_n_rad_s, zeta, sigma * scale,
                                    sample_time_s=rig.sample_time_s,
                                    reconstruction_cutoff_hz=rig.reconstruction_cutoff_hz,
                                    anti_aliasing_cutoff_hz=rig.anti_aliasing_cutoff_hz,
                                    min_modulus_margin=rig.min_modulus_margin)
        if scale != 1.0:
            verdict = dataclasses.replace(
                verdict, reason=f"with sigma x {scale:g} (sigma_tolerance): {verdict.reason}")
        if not verdict.stable:
            return verdict
        if worst is None or verdict.modulus_margin < worst.modulus_margin:
            worst = verdict
    return worst


def decide(scheme: str, omega_n_rad_s: float, zeta: float, sigma: float, *,
           rig: RigContext = RigContext(), bounds: EstimateBounds = EstimateBounds()) -> Decision:
    """The tuning for ``scheme`` from an estimate, accepted or refused with a reason."""
    tuning_rule(scheme)   # an unknown scheme is the caller's error: raised, not refused
    if scheme in FIXED_SCHEMES:
        return Decision(False, FIXED_SCHEMES[scheme])
    why = bounds.check(omega_n_rad_s, zeta, sigma)
    if why:
        return Decision(False, why)
    try:
        params = tuning_for(scheme, omega_n_rad_s, zeta, sigma, rig)
    except ValueError as err:
        return Decision(False, f"no tuning: {err}")
    names = get_law(scheme).param_names
    verdict = check_tuning(scheme, params, omega_n_rad_s, zeta, sigma, rig)
    values = tuple(float(v) for v in params)
    if not verdict.stable:
        return Decision(False, verdict.reason, names, values, verdict.modulus_margin)
    allowed = (f" over sigma -+{rig.sigma_tolerance:.3g} (designed for the top)"
               if rig.sigma_tolerance else "")
    return Decision(True, f"retuned from f1 {omega_n_rad_s / (2 * math.pi):.1f} Hz, "
                          f"modulus margin {verdict.modulus_margin:.3f}{allowed}",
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
