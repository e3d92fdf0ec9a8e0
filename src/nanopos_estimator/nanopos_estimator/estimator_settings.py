"""The estimator node's parameters (pure: validated here, declared by the node).

``method`` picks the estimator (``methods.METHODS``); ``settings`` is JSON text with that
method's keyword settings (for ``algebraic``: any key of ``algebraic.make_settings``, e.g.
``{"variant": "paper"}``). ``convergence`` and ``window_samples`` are two of the algebraic
estimator's settings declared as parameters of their own, so that ``ros2 param describe``
shows their choices and bounds; at ``variant`` and 0 they leave the variant's values alone.

The schema checks each value; the rules kept here involve more than that one value: the
algebraic parameters apply to ``method: algebraic`` only and may not be given in ``settings``
as well, ``window_samples`` 1 is neither "the variant's" (0) nor a window, and the settings
must build the estimator at ``sample_rate_hz``.
"""
from __future__ import annotations

import json
from typing import Any, Mapping

from nanopos_common.checks import ParameterError, check_values, fail
from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ, Parameter

from .algebraic import CONVERGENCE_RULES, MAX_WINDOW_SAMPLES, AlgebraicEstimator
from .methods import METHODS, make_estimator

__all__ = ["ESTIMATOR_PARAMETERS", "estimator_settings"]

OWNER = "estimator"
_VARIANTS = "variant"    # convergence: as the variant sets it

ESTIMATOR_PARAMETERS = (
    Parameter("method", "algebraic", "estimation method", choices=tuple(sorted(METHODS))),
    Parameter("settings", "{}", "the method's settings as JSON, e.g. {\"reset_time_s\": 0.015}"),
    Parameter("convergence", _VARIANTS, "algebraic only: the convergence criterion, ewma (seed "
              "000, eqs. 12-14) or moving_window (its ref. [17]); variant: the variant's",
              choices=(_VARIANTS, *CONVERGENCE_RULES)),
    Parameter("window_samples", 0, "algebraic only: W, the moving window's length in "
              "estimates (used by moving_window); 0: the variant's",
              minimum=0, maximum=MAX_WINDOW_SAMPLES),
    Parameter("sample_rate_hz", DEFAULT_SAMPLE_RATE_HZ, "sample rate the settings are checked "
              "against, Hz (the estimator itself takes the sample time of each block)",
              minimum=0.0, exclusive_minimum=True),
)
# the algebraic estimator's settings declared as parameters, each with its "not set" value
_ALGEBRAIC = {"convergence": _VARIANTS, "window_samples": 0}


def estimator_settings(values: Mapping[str, Any]) -> tuple[str, dict]:
    """``(method, settings)`` after checking that they make an estimator; ``settings`` holds
    the declared algebraic settings that are set."""
    v = check_values(ESTIMATOR_PARAMETERS, values, OWNER)
    try:
        settings = json.loads(v["settings"])
    except json.JSONDecodeError as err:
        fail(OWNER, "settings", v["settings"], f"is not valid JSON ({err.msg} at char {err.pos})")
    if not isinstance(settings, dict):
        fail(OWNER, "settings", v["settings"], "must be a JSON object")
    declared = {key: v[key] for key, unset in _ALGEBRAIC.items() if v[key] != unset}
    for key, value in declared.items():
        if METHODS[v["method"]].estimator is not AlgebraicEstimator:
            fail(OWNER, (key, "method"), [value, v["method"]],
                 "applies to method algebraic only")
        if key in settings:
            fail(OWNER, (key, "settings"), [value, settings[key]],
                 "given both as a parameter and in settings")
    if declared.get("window_samples") == 1:
        fail(OWNER, "window_samples", 1, f"must be 0 (the variant's) or a window of "
             f"2..{MAX_WINDOW_SAMPLES} estimates")
    settings.update(declared)
    try:
        make_estimator(v["method"], settings, 1.0 / v["sample_rate_hz"])
    except (TypeError, ValueError) as err:
        raise ParameterError(OWNER, ("settings", *declared), str(err)) from None
    return v["method"], settings
