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


def test_a_stage_takes_its_axes_parameters_prefixed():
    from nanopos_rig.rig_settings import build_stage_loop, rig_schema, stage_settings

    values = {"axes": ["x", "y"], "y.plant_preset": "seed000_y", "x.hysteresis_loop_width": 0.12,
              "y.creep_per_decade": 0.03, "x.scheme": "irc",
              "couplings": '[{"from": "x", "to": "y", "gain_db": -30, "modes": [1, 2]}]',
              "grating": '{"pitch": 0.5, "step_height": 2.0}'}
    stage = stage_settings(values)
    assert list(stage.axes) == ["x", "y"]
    assert stage.axes["x"].hysteresis.loop_width == 0.12 and stage.axes["x"].creep is None
    assert stage.axes["y"].creep.per_decade == 0.03 and stage.axes["y"].plant.n_modes == 4
    assert stage.couplings[0].to_axis == 1 and stage.couplings[0].modes == (1, 2)
    assert stage.grating.pitch == 0.5
    names = {p.name for p in rig_schema(["x", "y"])}
    assert {"x.scheme", "y.scheme", "sample_rate_hz", "couplings"} <= names
    assert "scheme" not in names
    assert build_stage_loop(stage).run_stage_block(30).height.shape == (30,)


@pytest.mark.parametrize("values, message", [
    ({"axes": ["x", "y"], "y.scheme": "warp"}, "rig parameter y.scheme: must be one of"),
    ({"axes": ["x", "x"]}, "must not name an axis twice"),
    ({"axes": ["x", "1y"]}, "rig parameter axes[2]: must be an identifier"),
    ({"axes": ["x", "y"], "couplings": '[{"from": "x", "to": "z", "gain_db": -30}]'},
     "couplings[1].to: must be one of the axes"),
    ({"axes": ["x", "y"], "couplings": '[{"from": "x", "to": "y", "gain_db": 6}]'},
     "couplings[1].gain_db: must be a number in [-200, 0] dB"),
    ({"axes": ["x", "y"], "couplings": '[{"from": "x", "to": "y", "gain_db": -30, "m": 1}]'},
     "couplings[1].m: unknown key"),
    ({"couplings": '[{"from": "x", "to": "y", "gain_db": -30}]'}, "two axes or more"),
    ({"grating": '{"pitch": 1.0}'}, "a grating is scanned by a stage of two axes"),
    ({"hysteresis_feedforward": True}, "rig parameter hysteresis_feedforward: needs a hysteresis"),
    ({"hysteresis_loop_width": 0.5}, "rig parameter hysteresis_loop_width: must be"),
    ({"creep_per_decade": -0.01}, "rig parameter creep_per_decade: must be >= 0"),
])
def test_stage_settings_are_refused_by_key(values, message):
    from nanopos_rig.rig_settings import stage_settings

    with pytest.raises(ValueError) as err:
        stage_settings(values)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_a_one_axis_rig_takes_the_front_end_by_its_own_names():
    settings = rig_settings({"hysteresis_loop_width": 0.1, "hysteresis_feedforward": True,
                             "creep_per_decade": 0.02, "dac_min_v": -8.0, "dac_max_v": 6.0})
    assert settings.hysteresis.stroke_v == 8.0 and settings.hysteresis_feedforward
    assert build_loop(settings).run_block(30).sensor_v.shape == (30,)


def test_a_stage_names_its_own_parameters_in_refusals():
    from nanopos_rig.rig_settings import stage_settings

    with pytest.raises(ParameterError) as err:
        stage_settings({"axes": ["x", "y"], "wait_for_readers": ["recorder"]})
    assert err.value.where == "wait_for_readers[1]"
    with pytest.raises(ParameterError) as err:
        stage_settings({"axes": ["x", "y"], "y.hysteresis_loop_width": 0.45})
    assert err.value.where == "y.hysteresis_loop_width" and "below 0.422" in str(err.value)
