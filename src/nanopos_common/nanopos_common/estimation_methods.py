"""The estimation methods' names and how each forgets old data: the vocabulary that the
estimator, the supervisor and the bring-up share (the estimator package maps each name to the
class that runs it, ``nanopos_estimator.methods``)."""

__all__ = ["FORGETTING", "METHOD_FORGETTING", "check_method",
           "identification_by_forgetting_factor"]

FORGETTING = ("none", "constant", "variable", "change_detecting")
"""How a method forgets old data: not at all, by a constant factor, by the variable factor of
seed 001, eq. 10, or by a short memory while a change is detected (``rls.DeltaRlsTracker``)."""

METHOD_FORGETTING = {"algebraic": "none", "rls": "none", "ff_rls": "constant",
                     "vff_rls": "variable", "delta_rls": "change_detecting"}
"""Every method by the name of the estimator node's ``method`` parameter (the value
``ParameterEstimate.method`` carries), with its way of forgetting."""


def check_method(name: str) -> str:
    """``name``, or a one-line ``ValueError`` naming it unless it is a method."""
    if not isinstance(name, str) or name not in METHOD_FORGETTING:
        raise ValueError(f"unknown estimation method {name!r}: must be one of "
                         f"{', '.join(sorted(METHOD_FORGETTING))}")
    return name


def identification_by_forgetting_factor(name: str) -> bool:
    """Whether identification is complete when the method's forgetting factor says so:
    ``lambda(k)`` of seed 001, eq. 10 above ``(1 + lambda_min) / 2`` (Sec. 4, item 2;
    Algorithm 1), so that the POEDM supervisor reads the forgetting factor instead of counting
    agreeing estimates. A name not in the table (a user's own estimator) has no such factor."""
    return METHOD_FORGETTING.get(name) == "variable"
