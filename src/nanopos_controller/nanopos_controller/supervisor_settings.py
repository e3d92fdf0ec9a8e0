"""The supervisor node's parameters (pure: validated here, declared by the node).

Every parameter is fixed once the node runs (``read_only``): the POEDM state machine is built
from them once.
"""
from __future__ import annotations

from typing import Any, Mapping

from nanopos_common.checks import check_values
from nanopos_common.schema import Parameter

from .poedm import PoedmSettings

__all__ = ["SUPERVISOR_PARAMETERS", "supervisor_settings"]

OWNER = "supervisor"
_DEFAULTS = PoedmSettings()
_FIXED = dict(read_only=True)
_NOT_NEGATIVE = dict(minimum=0.0, **_FIXED)
_ABOVE_ONE = dict(minimum=1.0, exclusive_minimum=True, **_FIXED)

SUPERVISOR_PARAMETERS = (
    Parameter("closed_loop_observer", _DEFAULTS.closed_loop_observer,
              "L_c: error_growth (EWMA|e| over its lowest since the loop closed), error_band "
              "(eq. 11, stationary) or log_error (eq. 11, non-stationary)",
              choices=("error_growth", "error_band", "log_error"), **_FIXED),
    Parameter("error_growth_limit", _DEFAULTS.error_growth_limit,
              "L_c0 of error_growth: closed loop is left when EWMA|e| exceeds this many times "
              "its lowest value since the loop closed", **_ABOVE_ONE),
    Parameter("error_range_index", _DEFAULTS.error_range_index,
              "a of eq. 11 (1.05..1.10 in seed 001): closed loop is left when "
              "EWMA|e| > (a - 1) EWMA|r|", **_ABOVE_ONE),
    Parameter("log_error_threshold", _DEFAULTS.log_error_threshold,
              "L_c0 of the log_error observer, log10 V", **_FIXED),
    Parameter("observer_weight", _DEFAULTS.observer_weight, "EWMA weight per block of L_c",
              minimum=0.0, exclusive_minimum=True, maximum=1.0, **_FIXED),
    Parameter("min_closed_loop_s", _DEFAULTS.min_closed_loop_s, "t_c0, simulated s",
              **_NOT_NEGATIVE),
    Parameter("min_identification_s", _DEFAULTS.min_identification_s, "t_o0, simulated s",
              **_NOT_NEGATIVE),
    Parameter("identification_std_v", _DEFAULTS.identification_std_v,
              "standard deviation of the identification noise r2, V", **_NOT_NEGATIVE),
    Parameter("lambda_min", _DEFAULTS.lambda_min, "VFF-RLS lambda_min: L_o0 = (1 + lambda_min)/2",
              minimum=0.0, exclusive_minimum=True, maximum=1.0, exclusive_maximum=True,
              **_FIXED),
    Parameter("min_estimates", _DEFAULTS.min_estimates,
              "agreeing converged estimates that complete an identification (no forgetting "
              "factor)", minimum=1, **_FIXED),
    Parameter("estimate_tolerance", _DEFAULTS.estimate_tolerance,
              "relative spread of agreeing estimates", minimum=0.0, exclusive_minimum=True,
              **_FIXED),
    Parameter("identify_at_s", [0.0], "simulated times, s, at which closed loop is left for an "
              "identification whatever L_c shows (a change the lab knows of: a payload, a new "
              "sample; the ~/identify service asks at once)", minimum=0.0, **_FIXED),
    Parameter("wait_for_estimate", True,
              "answer block k only after estimate k has arrived (deterministic in lockstep)",
              **_FIXED),
)


def supervisor_settings(values: Mapping[str, Any]) -> tuple[PoedmSettings, bool]:
    """``(PoedmSettings, wait_for_estimate)``; a bad value gives a one-line reason."""
    v = check_values(SUPERVISOR_PARAMETERS, values, OWNER)
    wait = v.pop("wait_for_estimate")
    v["identify_at_s"] = tuple(v["identify_at_s"])
    return PoedmSettings(**v), wait
