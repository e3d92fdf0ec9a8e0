"""The estimation methods: one name each, what each can do, and the estimator that runs it.

The names are the values of the estimator node's ``method`` parameter, as the scenarios and
``ParameterEstimate.method`` carry them: ``algebraic``, ``rls``, ``ff_rls``, ``vff_rls``,
``delta_rls``. Code that needs to know what a method can do asks its entry here
(``estimation_method(name).identification_by_forgetting_factor``) instead of testing the name.
"""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from nanopos_common.estimation_methods import (
    FORGETTING,
    METHOD_FORGETTING,
    check_method,
    identification_by_forgetting_factor,
)

from .algebraic import AlgebraicEstimator
from .rls import DeltaRlsTracker, FfRlsTracker, RlsTracker, VffRlsTracker

__all__ = ["Method", "METHODS", "FORGETTING", "estimation_method", "make_estimator"]

@dataclasses.dataclass(frozen=True)
class Method:
    """One estimation method.

    Attributes
    ----------
    estimator : type
        The class that runs it, built as ``estimator(sample_time_s, **settings)``; its
        ``method`` attribute is the method's name.
    title : str
        The name the papers and docs use.
    paper : str
        Where the method is defined.
    The way it forgets (one of ``FORGETTING``) is the shared vocabulary's
    (``nanopos_common.estimation_methods``), so that nodes below the estimator package ask the
    same table.
    """

    estimator: type
    title: str
    paper: str

    @property
    def name(self) -> str:
        """The value of the estimator node's ``method`` parameter."""
        return self.estimator.method

    @property
    def forgetting(self) -> str:
        return METHOD_FORGETTING[self.name]

    @property
    def has_forgetting_factor(self) -> bool:
        """The estimator forgets old data, and its ``forgetting_factor`` says by how much."""
        return self.forgetting != "none"

    @property
    def identification_by_forgetting_factor(self) -> bool:
        """Identification is complete when the forgetting factor says so: ``lambda(k)`` of
        seed 001, eq. 10 above ``(1 + lambda_min) / 2`` (Sec. 4, item 2; Algorithm 1). The POEDM
        supervisor then reads the estimator's forgetting factor instead of counting agreeing
        estimates."""
        return identification_by_forgetting_factor(self.name)

    def build(self, sample_time_s: float, settings: Mapping[str, Any]):
        """The estimator at ``sample_time_s`` with ``settings`` (its keyword settings)."""
        return self.estimator(sample_time_s, **settings)


METHODS = {m.name: m for m in (
    Method(AlgebraicEstimator, "algebraic estimator", "seed 000, Sec. II"),
    Method(RlsTracker, "RLS", "seed 001, Sec. 3 (eq. 5, lambda = 1)"),
    Method(FfRlsTracker, "FF-RLS", "seed 001, Sec. 5.1 (eq. 5, constant lambda)"),
    Method(VffRlsTracker, "VFF-RLS", "seed 001, Sec. 3 (eqs. 5, 8-10)"),
    Method(DeltaRlsTracker, "delta-RLS", "ours (docs/rls.md)"),
)}
"""Every method by name."""
assert set(METHODS) == set(METHOD_FORGETTING), "the methods and their vocabulary differ"


def estimation_method(name: str) -> Method:
    """The entry of ``name``, or a one-line ``ValueError`` naming it."""
    return METHODS[check_method(name)]


def make_estimator(method: str, settings: Mapping[str, Any], sample_time_s: float):
    """The estimator of ``method`` at ``sample_time_s`` with ``settings``."""
    return estimation_method(method).build(sample_time_s, settings)
