"""The controller node's parameters (pure: validated here, declared by the node)."""
from __future__ import annotations

import math
from typing import Any, Mapping

from nanopos_common.schema import Parameter

from .retune import RULES, EstimateBounds, Retuner, RigContext

__all__ = ["CONTROLLER_PARAMETERS", "controller_settings", "ControllerSettings"]

CONTROLLER_PARAMETERS = (
    Parameter("scheme", "irc", f"control law retuned from the estimates: {', '.join(sorted(RULES))}"),
    Parameter("auto_retune", True, "retune on every converged estimate"),
    Parameter("retune_from_mode", "any", "retune from estimates of any block, or only of "
              "open-loop identification blocks (POEDM: identification)"),
    Parameter("sample_rate_hz", 30000.0, "the rig's sample rate, Hz"),
    Parameter("dac_min_v", -10.0, "the rig's DAC range low end, V (the law's output limit)"),
    Parameter("dac_max_v", 10.0, "the rig's DAC range high end, V"),
    Parameter("reconstruction_cutoff_hz", 0.0, "the rig's reconstruction filter, Hz (0 = none)"),
    Parameter("anti_aliasing_cutoff_hz", 0.0, "the rig's anti-aliasing filter, Hz (0 = none)"),
    Parameter("min_modulus_margin", 0.1, "smallest accepted min|1 + L| of the predicted loop"),
    Parameter("min_frequency_hz", 50.0, "estimates of f1 below this are refused, Hz"),
    Parameter("max_frequency_hz", 5000.0, "estimates of f1 above this are refused, Hz"),
    Parameter("min_zeta", 1e-4, "estimates of zeta below this are refused"),
    Parameter("max_zeta", 0.3, "estimates of zeta above this are refused"),
    Parameter("min_sigma", 1.0, "estimates of sigma below this are refused"),
    Parameter("max_sigma", 1e5, "estimates of sigma above this are refused"),
    Parameter("min_retune_interval_s", 0.0, "simulated time between accepted retunes, s"),
    Parameter("beta_k_v", 2.0, "pi2 only: the limit beta_K of the feedback u_K (seed 003, "
              "eq. 5), V"),
)
_DEFAULTS = {p.name: p.default for p in CONTROLLER_PARAMETERS}


class ControllerSettings:
    def __init__(self, values: Mapping[str, Any]):
        self.values = dict(values)
        self.scheme = values["scheme"]
        self.auto_retune = values["auto_retune"]
        self.retune_from_mode = values["retune_from_mode"]
        self.min_retune_interval_s = values["min_retune_interval_s"]
        self.rig = RigContext(1.0 / values["sample_rate_hz"], values["dac_min_v"],
                              values["dac_max_v"], values["reconstruction_cutoff_hz"],
                              values["anti_aliasing_cutoff_hz"], values["min_modulus_margin"],
                              values["beta_k_v"])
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


def _fail(key, value, why):
    raise ValueError(f"controller parameter {key}: {why}, got {value!r}")


def controller_settings(values: Mapping[str, Any]) -> ControllerSettings:
    unknown = sorted(set(values) - set(_DEFAULTS))
    if unknown:
        raise ValueError(f"controller parameter {unknown[0]}: unknown parameter")
    v = {**_DEFAULTS, **values}
    if v["scheme"] not in RULES:
        _fail("scheme", v["scheme"], f"must be one of {', '.join(sorted(RULES))}")
    if v["retune_from_mode"] not in ("any", "identification"):
        _fail("retune_from_mode", v["retune_from_mode"], "must be any or identification")
    if not isinstance(v["auto_retune"], bool):
        _fail("auto_retune", v["auto_retune"], "must be true or false")
    for key in _DEFAULTS:
        if key in ("scheme", "auto_retune", "retune_from_mode"):
            continue
        value = v[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            _fail(key, value, "must be a finite number")
        v[key] = float(value)
    positive = ("sample_rate_hz", "min_modulus_margin", "min_frequency_hz", "max_frequency_hz",
                "min_zeta", "max_zeta", "min_sigma", "max_sigma", "beta_k_v")
    for key in positive:
        if v[key] <= 0:
            _fail(key, v[key], "must be > 0")
    for key in ("reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz", "min_retune_interval_s"):
        if v[key] < 0:
            _fail(key, v[key], "must be >= 0")
    for low, high in (("dac_min_v", "dac_max_v"), ("min_frequency_hz", "max_frequency_hz"),
                      ("min_zeta", "max_zeta"), ("min_sigma", "max_sigma")):
        if not v[low] < v[high]:
            _fail(f"{low}/{high}", [v[low], v[high]], "must have low < high")
    if v["max_zeta"] >= 1:
        _fail("max_zeta", v["max_zeta"], "must be < 1")
    if v["min_modulus_margin"] >= 1:
        _fail("min_modulus_margin", v["min_modulus_margin"], "must be < 1")
    nyquist_hz = v["sample_rate_hz"] / 2
    for key in ("reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz"):
        if v[key] > nyquist_hz:
            _fail(key, v[key], f"must be below the Nyquist frequency {nyquist_hz:g} Hz")
    return ControllerSettings(v)
