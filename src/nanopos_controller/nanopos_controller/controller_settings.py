"""The controller node's parameters (pure: validated here, declared by the node)."""
from __future__ import annotations

from typing import Any, Mapping

from nanopos_common.checks import check_values, fail
from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ, Parameter

from .retune import RULES, EstimateBounds, Retuner, RigContext

__all__ = ["CONTROLLER_PARAMETERS", "controller_settings", "ControllerSettings"]

OWNER = "controller"
_POSITIVE = dict(minimum=0.0, exclusive_minimum=True)
_NOT_NEGATIVE = dict(minimum=0.0)
_BELOW_ONE = dict(minimum=0.0, exclusive_minimum=True, maximum=1.0, exclusive_maximum=True)

CONTROLLER_PARAMETERS = (
    Parameter("scheme", "irc", "control law retuned from the estimates",
              choices=tuple(sorted(RULES))),
    Parameter("auto_retune", True, "retune on every converged estimate"),
    Parameter("retune_from_mode", "any", "retune from estimates of any block, or only of "
              "open-loop identification blocks (POEDM: identification)",
              choices=("any", "identification")),
    Parameter("sample_rate_hz", DEFAULT_SAMPLE_RATE_HZ, "the rig's sample rate, Hz", **_POSITIVE),
    Parameter("dac_min_v", -10.0, "the rig's DAC range low end, V (the law's output limit)"),
    Parameter("dac_max_v", 10.0, "the rig's DAC range high end, V"),
    Parameter("reconstruction_cutoff_hz", 0.0, "the rig's reconstruction filter, Hz (0 = none; "
              "at most the Nyquist frequency)", **_NOT_NEGATIVE),
    Parameter("anti_aliasing_cutoff_hz", 0.0, "the rig's anti-aliasing filter, Hz (0 = none; "
              "at most the Nyquist frequency)", **_NOT_NEGATIVE),
    Parameter("min_modulus_margin", 0.1, "smallest accepted min|1 + L| of the predicted loop",
              **_BELOW_ONE),
    Parameter("sigma_tolerance", 0.0, "relative error of the estimated sigma allowed for: "
              "the rule designs for sigma x (1 + this) and the loop must keep its margin with "
              "sigma scaled by 1 -+ this (0: the estimate as it is; a scenario sets a "
              "hysteretic stage's, 0.18 for a 12 % loop)", minimum=0.0, maximum=0.9),
    Parameter("min_frequency_hz", 50.0, "estimates of f1 below this are refused, Hz "
              "(below max_frequency_hz)", **_POSITIVE),
    Parameter("max_frequency_hz", 5000.0, "estimates of f1 above this are refused, Hz",
              **_POSITIVE),
    Parameter("min_zeta", 1e-4, "estimates of zeta below this are refused (below max_zeta)",
              **_POSITIVE),
    Parameter("max_zeta", 0.3, "estimates of zeta above this are refused", **_BELOW_ONE),
    Parameter("min_sigma", 1.0, "estimates of sigma below this are refused (below max_sigma)",
              **_POSITIVE),
    Parameter("max_sigma", 1e5, "estimates of sigma above this are refused", **_POSITIVE),
    Parameter("min_retune_interval_s", 0.0, "simulated time between accepted retunes, s",
              **_NOT_NEGATIVE),
    Parameter("beta_k_v", 2.0, "pi2 only: the limit beta_K of the feedback u_K (seed 003, "
              "eq. 5), V", **_POSITIVE),
)


class ControllerSettings:
    def __init__(self, values: Mapping[str, Any]):
        self.values = dict(values)
        self.scheme = values["scheme"]
        self.auto_retune = values["auto_retune"]
        self.retune_from_mode = values["retune_from_mode"]
        self.min_retune_interval_s = values["min_retune_interval_s"]
        self.rig = RigContext.from_rig(values)
        self.bounds = EstimateBounds(values["min_frequency_hz"], values["max_frequency_hz"],
                                     values["min_zeta"], values["max_zeta"], values["min_sigma"],
                                     values["max_sigma"])

    def configure(self, retuner: Retuner | None = None) -> Retuner:
        """A retuner with these settings, or ``retuner`` reconfigured (keeping its history)."""
        options = dict(auto_retune=self.auto_retune, retune_from_mode=self.retune_from_mode,
                       min_retune_interval_s=self.min_retune_interval_s, rig=self.rig,
                       bounds=self.bounds)
        if retuner is None:
            return Retuner(self.scheme, **options)
        retuner.configure(self.scheme, **options)
        return retuner


def controller_settings(values: Mapping[str, Any]) -> ControllerSettings:
    """Each parameter checked against ``CONTROLLER_PARAMETERS``, then the rules across them."""
    v = check_values(CONTROLLER_PARAMETERS, values, OWNER)
    for low, high in (("dac_min_v", "dac_max_v"), ("min_frequency_hz", "max_frequency_hz"),
                      ("min_zeta", "max_zeta"), ("min_sigma", "max_sigma")):
        if not v[low] < v[high]:
            fail(OWNER, (low, high), [v[low], v[high]], "must have low < high")
    nyquist_hz = v["sample_rate_hz"] / 2
    for key in ("reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz"):
        if v[key] > nyquist_hz:
            fail(OWNER, key, v[key], f"must be below the Nyquist frequency {nyquist_hz:g} Hz")
    return ControllerSettings(v)
