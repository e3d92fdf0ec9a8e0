"""The schema checks: types, inclusive and exclusive bounds, choices, array items, unknown keys,
each refused in one line naming the key and the value."""
import math

import numpy as np
import pytest

from nanopos_common.checks import (
    ParameterError,
    check_values,
    constraint_text,
    finite,
    inclusive_bounds,
    positive,
    refuse_unknown_keys,
)
from nanopos_common.schema import Parameter

SCHEMA = (
    Parameter("rate_hz", 100.0, "a rate", minimum=0.0, exclusive_minimum=True),
    Parameter("ratio", 0.5, "a ratio", minimum=0.0, maximum=1.0, exclusive_maximum=True),
    Parameter("count", 3, "a count", minimum=1, maximum=10),
    Parameter("offset", 0.0, "any finite number"),
    Parameter("mode", "a", "a choice", choices=("a", "b")),
    Parameter("enabled", True, "a switch"),
    Parameter("names", [""], "names", choices=("x", "y")),
    Parameter("gains", [0.0], "gains", minimum=0.0),
    Parameter("levels", [0], "levels", minimum=0, maximum=3),
)


def test_defaults_fill_in_and_numbers_normalize():
    values = check_values(SCHEMA, {"rate_hz": 50, "names": ["x", ""], "gains": [1, 2.5]}, "toy")
    assert values == {"rate_hz": 50.0, "ratio": 0.5, "count": 3, "offset": 0.0, "mode": "a",
                      "enabled": True, "names": ["x"], "gains": [1.0, 2.5], "levels": []}
    assert isinstance(values["rate_hz"], float)


@pytest.mark.parametrize("key, value, message", [
    ("rate_hz", 0.0, "toy parameter rate_hz: must be > 0, got 0.0"),
    ("rate_hz", math.inf, "toy parameter rate_hz: must be a finite number, got inf"),
    ("rate_hz", "fast", "toy parameter rate_hz: must be a finite number, got 'fast'"),
    ("rate_hz", True, "toy parameter rate_hz: must be a finite number, got True"),
    ("ratio", 1.0, "toy parameter ratio: must be >= 0 and < 1, got 1.0"),
    ("ratio", -0.1, "toy parameter ratio: must be >= 0 and < 1, got -0.1"),
    ("count", 0, "toy parameter count: must be an integer in 1..10, got 0"),
    ("count", 2.0, "toy parameter count: must be an integer in 1..10, got 2.0"),
    ("offset", math.nan, "toy parameter offset: must be a finite number, got nan"),
    ("mode", "c", "toy parameter mode: must be one of a, b, got 'c'"),
    ("mode", 1, "toy parameter mode: must be a string, got 1"),
    ("enabled", "yes", "toy parameter enabled: must be true or false, got 'yes'"),
    ("names", ["x", "z"], "toy parameter names[2]: must be one of x, y, got 'z'"),
    ("names", "x", "toy parameter names: must be a list of strings, got 'x'"),
    ("gains", [1.0, -1.0], "toy parameter gains[2]: must be >= 0, got -1.0"),
    ("gains", [None], "toy parameter gains[1]: must be a finite number, got None"),
    ("levels", [1, 4], "toy parameter levels[2]: must be an integer in 0..3, got 4"),
])
def test_a_bad_value_names_key_index_and_value(key, value, message):
    with pytest.raises(ParameterError) as err:
        check_values(SCHEMA, {key: value}, "toy")
    assert str(err.value) == message
    assert err.value.key == key and isinstance(err.value, ValueError)


def test_unknown_key_and_relocated_message():
    with pytest.raises(ParameterError, match="^toy parameter rate_khz: unknown parameter$"):
        check_values(SCHEMA, {"rate_khz": 1.0}, "toy")
    with pytest.raises(ParameterError) as err:
        check_values(SCHEMA, {"gains": [1.0, -2.0]}, "toy")
    assert err.value.index == 2
    assert err.value.at("axes.x.gains[2]") == "axes.x.gains[2]: must be >= 0, got -2.0"


def test_exclusive_bounds_have_the_closest_inclusive_range():
    lo, hi = inclusive_bounds(SCHEMA[0])
    assert lo == math.nextafter(0.0, 1.0) and hi == 1.7976931348623157e308
    lo, hi = inclusive_bounds(SCHEMA[1])
    assert lo == 0.0 and hi == math.nextafter(1.0, 0.0) and hi < 1.0
    assert inclusive_bounds(SCHEMA[2]) == (1, 10)
    assert inclusive_bounds(SCHEMA[3]) is None
    assert constraint_text(SCHEMA[0]) == "finite, > 0"
    assert constraint_text(SCHEMA[1]) == "finite, >= 0 and < 1"
    assert constraint_text(SCHEMA[2]) == ">= 1 and <= 10"
    assert constraint_text(SCHEMA[4]) == "one of a, b"
    assert constraint_text(SCHEMA[6]) == "each one of x, y"
    assert constraint_text(SCHEMA[7]) == "each finite, >= 0"


@pytest.mark.parametrize("kwargs", [
    dict(default="a", minimum=0.0), dict(default=1.0, choices=("a",)),
    dict(default=1, minimum=0, exclusive_minimum=True), dict(default=1.0, exclusive_maximum=True),
    dict(default=1.0, minimum=2.0, maximum=1.0), dict(default=[]),
])
def test_inconsistent_declarations_are_refused(kwargs):
    with pytest.raises((TypeError, ValueError)):
        Parameter("p", description="", **kwargs)


@pytest.mark.parametrize("value", [float("nan"), float("inf"), "1", None, True])
def test_finite_refuses_what_is_not_a_finite_number(value):
    with pytest.raises(ValueError, match=r"^gain must be a finite number, got "):
        finite("gain", value)


@pytest.mark.parametrize("value, allow_zero, sign", [(0.0, False, ">"), (-1.0, True, ">="),
                                                     (float("nan"), False, ">")])
def test_positive_names_the_argument_and_the_bound(value, allow_zero, sign):
    with pytest.raises(ValueError, match=rf"^sample_time_s must be a finite number {sign} 0, "):
        positive("sample_time_s", value, allow_zero=allow_zero)


def test_number_checks_give_floats_of_any_real_number():
    assert finite("x", np.int64(3)) == 3.0 and type(finite("x", np.int64(3))) is float
    assert positive("x", np.float32(0.5)) == 0.5
    assert positive("x", 0, allow_zero=True) == 0.0


def test_unknown_keys_are_named_with_the_known_ones():
    refuse_unknown_keys("events", {"time_s": 1}, ("kind", "time_s"))
    with pytest.raises(ValueError) as err:
        refuse_unknown_keys("events", {"time_s": 1, "speed": 2, "colour": 3}, ("kind", "time_s"),
                            what=" for a payload event")
    assert str(err.value) == ("events.colour: unknown key for a payload event "
                              "(known: kind, time_s)")
