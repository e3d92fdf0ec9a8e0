"""Every rig parameter refuses bad values with a one-line reason naming the key and value."""
import math

import pytest

from nanopos_common.checks import ParameterError
from nanopos_rig.rig_settings import RIG_PARAMETERS, RUNTIME_PARAMETERS, build_loop, rig_settings

NAN, INF = float("nan"), float("inf")

BAD = [
    ("sample_rate_hz", 0.0), ("sample_rate_hz", -30000.0), ("sample_rate_hz", NAN),
    ("sample_rate_hz", INF), ("sample_rate_hz", 1e9), ("sample_rate_hz", "fast"),
    ("block_size", 0), ("block_size", -3), ("block_size", 2.5), ("block_size", True),
    ("duration_s", -1.0), ("duration_s", NAN),
    ("pacing", "warp"), ("lockstep_peers", ["estimator", "oracle"]),
    ("lockstep_timeout_s", 0.0), ("wait_for_readers", ["recorder"]), ("startup_timeout_s", -1.0),
    ("seed", -1), ("plant_preset", "no_such_stage"),
    ("dac_bits", 33), ("dac_bits", -1), ("adc_bits", 1.5), ("dac_min_v", NAN),
    ("adc_max_v", -20.0), ("amplifier_gain", 0.0), ("amplifier_limit_v", -1.0),
    ("sensor_gain_v_per_unit", 0.0), ("sensor_noise_std_v", -1e-3),
    ("reconstruction_cutoff_hz", -5.0), ("anti_aliasing_cutoff_hz", 16000.0),
    ("reference", "{not json"), ("reference", '{"kind": "wobble"}'),
    ("reference", '{"kind": "step"}'), ("reference", '{"kind": "sine", "amplitude_v": 1, '
                                                     '"frequency_hz": -5}'),
    ("events", '{"time_s": 1}'), ("events", '[{"time_s": 0.1}]'),
    ("identification_std_v", -0.1), ("scheme", "pid_of_doom"),
    ("tuning_names", ["k_ff", "k_x"]), ("tuning_values", [1.0, NAN]),
    ("mode_zeta", [1.5]), ("mode_frequency_hz", [-500.0]), ("mode_sigma", ["big"]),
    ("wait_for_readers", ["recorder"]), ("wait_for_readers", "/recorder"),
    ("clock_period_s", -0.01), ("clock_period_s", INF), ("scalars_period_s", -1.0),
]


@pytest.mark.parametrize("key, value", BAD, ids=[f"{k}={v!r}" for k, v in BAD])
def test_bad_value_is_refused_with_the_key(key, value):
    values = {key: value}
    if key == "tuning_names":
        values["tuning_values"] = [1.0, 2.0]
    if key == "tuning_values":
        values["tuning_names"] = ["k_ff", "k_x"]
    if key.startswith("mode_"):
        values.update({"plant_preset": "", "mode_frequency_hz": [500.0], "mode_zeta": [0.02],
                       "mode_sigma": [2000.0], key: value})
    with pytest.raises(ParameterError) as err:
        rig_settings(values)
    message = str(err.value)
    assert key in err.value.keys      # the key itself, or one of a pair (adc_min_v/adc_max_v)
    assert message.startswith(f"rig parameter {err.value.where}: ")
    assert "\n" not in message


@pytest.mark.parametrize("values, message", [
    ({"sample_rate_hz": -1.0}, "rig parameter sample_rate_hz: must be >= 1000 and <= 1e+06, "
                               "got -1.0"),
    ({"block_size": 0}, "rig parameter block_size: must be an integer in 1..100000, got 0"),
    ({"lockstep_timeout_s": 0.0}, "rig parameter lockstep_timeout_s: must be > 0, got 0.0"),
    ({"pacing": "warp"}, "rig parameter pacing: must be one of lockstep, realtime, fast, "
                         "got 'warp'"),
    ({"lockstep_peers": ["estimator", "oracle"]},
     "rig parameter lockstep_peers[2]: must be one of estimator, supervisor, controller, "
     "got 'oracle'"),
    ({"wait_for_readers": ["/recorder", "viewer"]},
     "rig parameter wait_for_readers[2]: must be a fully qualified node name (starting with /), "
     "got 'viewer'"),
    ({"sample_rate_khz": 30.0}, "rig parameter sample_rate_khz: unknown parameter"),
])
def test_messages_name_the_key_and_the_value(values, message):
    with pytest.raises(ValueError) as err:
        rig_settings(values)
    assert str(err.value) == message


def test_a_bad_mode_is_named_by_its_array_and_index():
    with pytest.raises(ParameterError) as err:
        rig_settings({"plant_preset": "", "mode_frequency_hz": [500.0, 900.0],
                      "mode_zeta": [0.02, 1.5], "mode_sigma": [2000.0, 2000.0]})
    assert (err.value.key, err.value.index, err.value.value) == ("mode_zeta", 2, 1.5)


def test_new_reader_and_period_parameters():
    settings = rig_settings({})
    assert settings.wait_for_readers == ()
    assert settings.clock_period_s == settings.scalars_period_s == 0.01
    settings = rig_settings({"wait_for_readers": ["/recorder", ""], "clock_period_s": 0.0,
                             "scalars_period_s": 0.05})
    assert settings.wait_for_readers == ("/recorder",)     # "" is the empty-list filler
    assert (settings.clock_period_s, settings.scalars_period_s) == (0.0, 0.05)


def test_only_the_pacing_parameters_change_while_running():
    assert RUNTIME_PARAMETERS == {"pacing", "lockstep_peers", "lockstep_timeout_s"}
    assert all(p.read_only for p in RIG_PARAMETERS if p.name not in RUNTIME_PARAMETERS)


def test_custom_modes_without_preset():
    settings = rig_settings({"plant_preset": "", "mode_frequency_hz": [500.0],
                             "mode_zeta": [0.02], "mode_sigma": [2000.0]})
    assert settings.plant.modes[0].omega_n_rad_s == pytest.approx(2 * math.pi * 500.0)
    with pytest.raises(ValueError, match="mode_"):
        rig_settings({"plant_preset": "", "mode_frequency_hz": [500.0], "mode_zeta": [1.5],
                      "mode_sigma": [2000.0]})
    with pytest.raises(ValueError, match="mode_frequency_hz"):
        rig_settings({"plant_preset": "", "mode_frequency_hz": [500.0, 900.0],
                      "mode_zeta": [0.02], "mode_sigma": [2000.0]})


def test_unknown_parameter_is_refused():
    with pytest.raises(ValueError, match="sample_rate_khz"):
        rig_settings({"sample_rate_khz": 30.0})


def test_defaults_build_a_loop():
    settings = rig_settings({})
    loop = build_loop(settings)
    assert loop.sample_time_s == pytest.approx(1 / 30000)
    assert settings.total_blocks == 0
    assert {p.name for p in RIG_PARAMETERS} >= {"pacing", "reference", "events", "scheme"}


def test_total_blocks_from_duration():
    assert rig_settings({"duration_s": 0.3, "block_size": 30}).total_blocks == 300
