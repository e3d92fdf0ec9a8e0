"""The estimator node's parameters (pure: validated here, declared by the node).

``method`` picks the estimator; ``settings`` is JSON text with that method's keyword settings
(for ``algebraic``: any key of ``algebraic.make_settings``, e.g. ``{"variant": "paper"}``),
validated by building the estimator once.
"""
from __future__ import annotations

import json
from typing import Any, Mapping

from nanopos_common.checks import ParameterError, check_values, fail
from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ, Parameter

from .algebraic import AlgebraicEstimator
from .rls import DeltaRlsTracker, FfRlsTracker, RlsTracker, VffRlsTracker

__all__ = ["ESTIMATOR_PARAMETERS", "METHODS", "estimator_settings", "make_estimator"]

METHODS = {"algebraic": AlgebraicEstimator, "vff_rls": VffRlsTracker, "ff_rls": FfRlsTracker,
           "rls": RlsTracker, "delta_rls": DeltaRlsTracker}
OWNER = "estimator"

ESTIMATOR_PARAMETERS = (
    Parameter("method", "algebraic", "estimation method", choices=tuple(sorted(METHODS))),
    Parameter("settings", "{}", "the method's settings as JSON, e.g. {\"reset_time_s\": 0.015}"),
    Parameter("sample_rate_hz", DEFAULT_SAMPLE_RATE_HZ, "sample rate the settings are checked "
              "against, Hz (the estimator itself takes the sample time of each block)",
              minimum=0.0, exclusive_minimum=True),
)


def make_estimator(method: str, settings: Mapping[str, Any], sample_time_s: float):
    return METHODS[method](sample_time_s, **settings)


def estimator_settings(values: Mapping[str, Any]) -> tuple[str, dict]:
    """``(method, settings)`` after checking that they make an estimator."""
    v = check_values(ESTIMATOR_PARAMETERS, values, OWNER)
    try:
        settings = json.loads(v["settings"])
    except json.JSONDecodeError as err:
        fail(OWNER, "settings", v["settings"], f"is not valid JSON ({err.msg} at char {err.pos})")
    if not isinstance(settings, dict):
        fail(OWNER, "settings", v["settings"], "must be a JSON object")
    try:
        make_estimator(v["method"], settings, 1.0 / v["sample_rate_hz"])
    except (TypeError, ValueError) as err:
        raise ParameterError(OWNER, "settings", str(err)) from None
    return v["method"], settings
