"""The estimator node's parameters (pure: validated here, declared by the node).

``method`` picks the estimator; ``settings`` is JSON text with that method's keyword settings
(for ``algebraic``: any key of ``algebraic.make_settings``, e.g. ``{"variant": "paper"}``),
validated by building the estimator once.
"""
from __future__ import annotations

import json
from typing import Any, Mapping

from nanopos_common.schema import Parameter

from .algebraic import AlgebraicEstimator
from .rls import DeltaRlsTracker, FfRlsTracker, RlsTracker, VffRlsTracker

__all__ = ["ESTIMATOR_PARAMETERS", "METHODS", "estimator_settings", "make_estimator"]

METHODS = {"algebraic": AlgebraicEstimator, "vff_rls": VffRlsTracker, "ff_rls": FfRlsTracker,
           "rls": RlsTracker, "delta_rls": DeltaRlsTracker}

ESTIMATOR_PARAMETERS = (
    Parameter("method", "algebraic", f"estimation method: {', '.join(sorted(METHODS))}"),
    Parameter("settings", "{}", "the method's settings as JSON, e.g. {\"reset_time_s\": 0.015}"),
    Parameter("sample_rate_hz", 30000.0, "sample rate the settings are checked against, Hz "
              "(the estimator itself takes the sample time of each block)"),
)
_DEFAULTS = {p.name: p.default for p in ESTIMATOR_PARAMETERS}


def _fail(key, value, why):
    raise ValueError(f"estimator parameter {key}: {why}, got {value!r}")


def make_estimator(method: str, settings: Mapping[str, Any], sample_time_s: float):
    return METHODS[method](sample_time_s, **settings)


def estimator_settings(values: Mapping[str, Any]) -> tuple[str, dict]:
    """``(method, settings)`` after checking that they make an estimator."""
    unknown = sorted(set(values) - set(_DEFAULTS))
    if unknown:
        raise ValueError(f"estimator parameter {unknown[0]}: unknown parameter")
    v = {**_DEFAULTS, **values}
    if v["method"] not in METHODS:
        _fail("method", v["method"], f"must be one of {', '.join(sorted(METHODS))}")
    if not isinstance(v["settings"], str):
        _fail("settings", v["settings"], "must be JSON text")
    try:
        settings = json.loads(v["settings"])
    except json.JSONDecodeError as err:
        _fail("settings", v["settings"], f"is not valid JSON ({err.msg} at char {err.pos})")
    if not isinstance(settings, dict):
        _fail("settings", v["settings"], "must be a JSON object")
    rate = v["sample_rate_hz"]
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
        _fail("sample_rate_hz", rate, "must be a number > 0")
    try:
        make_estimator(v["method"], settings, 1.0 / rate)
    except (TypeError, ValueError) as err:
        raise ValueError(f"estimator parameter settings: {err}") from None
    return v["method"], settings
