"""The estimator node's parameters: every method builds, bad values are one-line reasons."""
import json

import pytest

from nanopos_estimator.estimator_settings import METHODS, estimator_settings


@pytest.mark.parametrize("method", sorted(METHODS))
def test_every_method_builds_with_its_defaults(method):
    assert estimator_settings({"method": method}) == (method, {})


@pytest.mark.parametrize("values, key", [
    ({"method": "kalman"}, "method"),
    ({"settings": "{not json"}, "settings"),
    ({"settings": "[1, 2]"}, "settings"),
    ({"settings": json.dumps({"tolerance": -1.0})}, "tolerance"),
    ({"settings": json.dumps({"no_such_setting": 1})}, "no_such_setting"),
    ({"settings": json.dumps({"reset_time_s": 1e-6})}, "reset_time_s"),
    ({"sample_rate_hz": 0.0}, "sample_rate_hz"),
    ({"sample_rate_hz": "fast"}, "sample_rate_hz"),
    ({"gain": 1.0}, "gain"),
])
def test_bad_estimator_parameters(values, key):
    with pytest.raises(ValueError) as err:
        estimator_settings(values)
    assert key in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("values, message", [
    ({"sample_rate_hz": 0.0}, "estimator parameter sample_rate_hz: must be > 0, got 0.0"),
    ({"method": "kalman"}, "estimator parameter method: must be one of algebraic, delta_rls, "
                           "ff_rls, rls, vff_rls, got 'kalman'"),
    ({"gain": 1.0}, "estimator parameter gain: unknown parameter"),
])
def test_messages_name_the_key_and_the_value(values, message):
    with pytest.raises(ValueError) as err:
        estimator_settings(values)
    assert str(err.value) == message
