"""The estimator node's parameters: every method builds, bad values are one-line reasons."""
import json

import numpy as np
import pytest

from nanopos_common.checks import constraint_text, inclusive_bounds
from nanopos_estimator.algebraic import MAX_WINDOW_SAMPLES
from nanopos_estimator.block_answers import BlockEstimator
from nanopos_estimator.estimator_settings import ESTIMATOR_PARAMETERS, estimator_settings
from nanopos_estimator.methods import METHODS, make_estimator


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


# --- the algebraic estimator's convergence and window_samples as declared parameters -------

def test_convergence_and_window_samples_are_declared_with_choices_and_bounds():
    schema = {p.name: p for p in ESTIMATOR_PARAMETERS}
    assert schema["convergence"].choices == ("variant", "ewma", "moving_window")
    assert schema["convergence"].default == "variant"
    width = schema["window_samples"]
    assert (width.default, width.minimum, width.maximum) == (0, 0, MAX_WINDOW_SAMPLES)
    assert constraint_text(schema["convergence"]) == "one of variant, ewma, moving_window"
    assert inclusive_bounds(width) == (0, MAX_WINDOW_SAMPLES)


def test_unset_they_leave_the_variant_alone():
    assert estimator_settings({"convergence": "variant", "window_samples": 0}) == ("algebraic", {})
    method, settings = estimator_settings({"settings": '{"variant": "fast"}'})
    built = make_estimator(method, settings, 1 / 30000).settings
    assert (built.convergence, built.window_samples) == ("moving_window", 11)


def test_set_they_reach_the_estimator():
    method, settings = estimator_settings({"convergence": "moving_window", "window_samples": 20})
    assert settings == {"convergence": "moving_window", "window_samples": 20}
    built = make_estimator(method, settings, 1 / 30000).settings
    assert (built.convergence, built.window_samples) == ("moving_window", 20)
    blocks = BlockEstimator(method, settings)
    answer = blocks.answer(0, 0, 1 / 30000, 0, np.zeros(30), np.zeros(30))
    assert blocks.estimator.settings.window_samples == 20 and not answer.converged
    _, fast_ewma = estimator_settings({"convergence": "ewma", "settings": '{"variant": "fast"}'})
    assert make_estimator("algebraic", fast_ewma, 1 / 30000).settings.convergence == "ewma"


@pytest.mark.parametrize("values, message", [
    ({"convergence": "moving"}, "estimator parameter convergence: must be one of variant, "
                                "ewma, moving_window, got 'moving'"),
    ({"window_samples": MAX_WINDOW_SAMPLES + 1}, "estimator parameter window_samples: must be "
                                                 f"an integer in 0..{MAX_WINDOW_SAMPLES}, got "
                                                 f"{MAX_WINDOW_SAMPLES + 1}"),
    ({"window_samples": 12.0}, f"estimator parameter window_samples: must be an integer in "
                               f"0..{MAX_WINDOW_SAMPLES}, got 12.0"),
    ({"window_samples": 1}, f"estimator parameter window_samples: must be 0 (the variant's) or "
                            f"a window of 2..{MAX_WINDOW_SAMPLES} estimates, got 1"),
    ({"method": "vff_rls", "convergence": "ewma"},
     "estimator parameter convergence/method: applies to method algebraic only, got "
     "['ewma', 'vff_rls']"),
    ({"method": "delta_rls", "window_samples": 20},
     "estimator parameter window_samples/method: applies to method algebraic only, got "
     "[20, 'delta_rls']"),
    ({"window_samples": 20, "settings": '{"window_samples": 30}'},
     "estimator parameter window_samples/settings: given both as a parameter and in settings, "
     "got [20, 30]"),
])
def test_bad_values_and_combinations_are_refused_in_one_line(values, message):
    with pytest.raises(ValueError) as err:
        estimator_settings(values)
    assert str(err.value) == message


def test_a_window_that_cannot_fill_names_both_parameters():
    with pytest.raises(ValueError) as err:
        estimator_settings({"convergence": "moving_window", "window_samples": 4000})
    message = str(err.value)
    assert message.startswith("estimator parameter settings/convergence/window_samples: "
                              "window_samples=4000: the moving window must fill")
    assert "\n" not in message
