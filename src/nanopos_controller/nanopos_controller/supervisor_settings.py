"""The supervisor node's parameters (pure: validated here, declared by the node)."""
from __future__ import annotations

from typing import Any, Mapping

from nanopos_common.schema import Parameter

from .poedm import PoedmSettings

__all__ = ["SUPERVISOR_PARAMETERS", "supervisor_settings"]

_DEFAULTS = PoedmSettings()
SUPERVISOR_PARAMETERS = (
    Parameter("closed_loop_observer", _DEFAULTS.closed_loop_observer,
              "L_c: error_growth (EWMA|e| over its lowest since the loop closed), error_band "
              "(eq. 11, stationary) or log_error (eq. 11, non-stationary)"),
    Parameter("error_growth_limit", _DEFAULTS.error_growth_limit,
              "L_c0 of error_growth: closed loop is left when EWMA|e| exceeds this many times "
              "its lowest value since the loop closed"),
    Parameter("error_range_index", _DEFAULTS.error_range_index,
              "a of eq. 11 (1.05..1.10): closed loop is left when EWMA|e| > (a - 1) EWMA|r|"),
    Parameter("log_error_threshold", _DEFAULTS.log_error_threshold,
              "L_c0 of the log_error observer, log10 V"),
    Parameter("observer_weight", _DEFAULTS.observer_weight, "EWMA weight per block of L_c"),
    Parameter("min_closed_loop_s", _DEFAULTS.min_closed_loop_s, "t_c0, simulated s"),
    Parameter("min_identification_s", _DEFAULTS.min_identification_s, "t_o0, simulated s"),
    Parameter("identification_std_v", _DEFAULTS.identification_std_v,
              "standard deviation of the identification noise r2, V"),
    Parameter("lambda_min", _DEFAULTS.lambda_min, "VFF-RLS lambda_min: L_o0 = (1 + lambda_min)/2"),
    Parameter("min_estimates", _DEFAULTS.min_estimates,
              "agreeing converged estimates that complete an identification (no forgetting factor)"),
    Parameter("estimate_tolerance", _DEFAULTS.estimate_tolerance,
              "relative spread of agreeing estimates"),
    Parameter("wait_for_estimate", True,
              "answer block k only after estimate k has arrived (deterministic in lockstep)"),
)
_NAMES = {p.name for p in SUPERVISOR_PARAMETERS}


def supervisor_settings(values: Mapping[str, Any]) -> tuple[PoedmSettings, bool]:
    """``(PoedmSettings, wait_for_estimate)``; a bad value gives a one-line reason."""
    unknown = sorted(set(values) - _NAMES)
    if unknown:
        raise ValueError(f"supervisor parameter {unknown[0]}: unknown parameter")
    values = dict(values)
    wait = values.pop("wait_for_estimate", True)
    if not isinstance(wait, bool):
        raise ValueError(f"supervisor parameter wait_for_estimate: must be true or false, "
                         f"got {wait!r}")
    for key in ("error_range_index", "log_error_threshold", "error_growth_limit",
                "observer_weight",
                "min_closed_loop_s", "min_identification_s", "identification_std_v",
                "lambda_min", "estimate_tolerance"):
        if key in values and isinstance(values[key], int) and not isinstance(values[key], bool):
            values[key] = float(values[key])
    try:
        return PoedmSettings(**values), wait
    except TypeError as err:
        raise ValueError(f"supervisor parameters: {err}") from None
