"""The methods registry: one entry per method under the name users write, capabilities that
match what the estimators do, and a one-line refusal of an unknown name."""
import math

import numpy as np
import pytest

from nanopos_estimator.algebraic import AlgebraicEstimator
from nanopos_estimator.estimator_settings import ESTIMATOR_PARAMETERS
from nanopos_estimator.methods import FORGETTING, METHODS, estimation_method, make_estimator
from nanopos_estimator.rls import (
    TRACKER_METHODS,
    DeltaRlsTracker,
    FfRlsTracker,
    RlsTracker,
    VffRlsTracker,
    make_settings,
    track_resonance,
)

T_S = 1e-4
NAMES = ("algebraic", "rls", "ff_rls", "vff_rls", "delta_rls")   # as config/scenarios write them


def test_every_method_has_one_entry_under_the_parameter_value():
    assert sorted(METHODS) == sorted(NAMES)
    choices = {p.name: p for p in ESTIMATOR_PARAMETERS}["method"].choices
    assert choices == tuple(sorted(NAMES))
    classes = [m.estimator for m in METHODS.values()]
    assert sorted(c.__name__ for c in classes) == sorted(
        c.__name__ for c in (AlgebraicEstimator, RlsTracker, FfRlsTracker, VffRlsTracker,
                             DeltaRlsTracker))
    for name, method in METHODS.items():
        assert method.name == name == method.estimator.method
        assert method.title and method.paper and method.forgetting in FORGETTING
    assert set(TRACKER_METHODS) == set(NAMES) - {"algebraic"}


@pytest.mark.parametrize("name", NAMES)
def test_make_estimator_builds_the_entry_class(name):
    estimator = make_estimator(name, {}, T_S)
    assert type(estimator) is METHODS[name].estimator
    assert estimator.update(np.zeros(30), np.zeros(30)) == []


def test_capabilities():
    forgetting = {name: m.has_forgetting_factor for name, m in METHODS.items()}
    assert forgetting == {"algebraic": False, "rls": False, "ff_rls": True, "vff_rls": True,
                          "delta_rls": True}
    by_lambda = [name for name, m in METHODS.items() if m.identification_by_forgetting_factor]
    assert by_lambda == ["vff_rls"]


def test_capabilities_match_what_the_trackers_do():
    """A method without forgetting reports lambda = 1, a constant one its factor, VFF-RLS a
    lambda(k) that moves (eq. 10), delta-RLS one of its two memories (``1 - T_s / T_0``)."""
    rng = np.random.default_rng(0)
    u = rng.standard_normal(3000)
    y = np.convolve(u, [0.0, 0.02, 0.03, 0.02])[:3000] + 1e-3 * rng.standard_normal(3000)
    lam = {name: track_resonance(u, y, T_S, name).forgetting_factor[500:]
           for name in TRACKER_METHODS}
    assert np.all(lam["rls"] == 1.0)
    assert np.all(lam["ff_rls"] == 0.995)
    assert np.unique(lam["vff_rls"]).size > 1000
    assert set(np.unique(lam["delta_rls"])) <= {1.0 - T_S / 0.05, 1.0 - T_S / 0.001}
    assert not hasattr(AlgebraicEstimator(1 / 30000), "forgetting_factor")


@pytest.mark.parametrize("bad", ["kalman", "vff", "VFF_RLS", "", None, 3])
def test_unknown_method_is_refused_with_a_one_line_error_naming_it(bad):
    with pytest.raises(ValueError) as err:
        estimation_method(bad)
    message = str(err.value)
    assert repr(bad) in message and "\n" not in message
    assert message.endswith("must be one of algebraic, delta_rls, ff_rls, rls, vff_rls")
    with pytest.raises(ValueError):
        make_estimator(bad, {}, T_S)


def test_the_trackers_take_the_same_names_only():
    for name in ("rls", "ff_rls", "vff_rls", "delta_rls"):
        assert make_settings(name, T_S).method == name
    for former in ("ff", "vff", "delta", "kalman"):
        with pytest.raises(ValueError, match=repr(former)):
            make_settings(former, T_S)
    assert math.isfinite(make_settings("vff_rls", T_S).min_forgetting_factor)


def test_the_shared_vocabulary_is_the_registry_s():
    from nanopos_common.estimation_methods import (
        METHOD_FORGETTING,
        identification_by_forgetting_factor,
    )

    assert METHOD_FORGETTING == {name: m.forgetting for name, m in METHODS.items()}
    assert [n for n in METHODS if identification_by_forgetting_factor(n)] == ["vff_rls"]
    assert identification_by_forgetting_factor("my_own_kalman") is False
