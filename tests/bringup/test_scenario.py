"""Scenario files: the shipped ones load, every bad key or value is refused by name."""
import pathlib

import pytest
import yaml

from nanopos_bringup.scenario import load_scenario, scenario_from_mapping
from nanopos_common.paths import config_dir

SCENARIOS = sorted((pathlib.Path(__file__).resolve().parents[2] / "config" /
                    "scenarios").glob("*.yaml"))


def _base():
    return {"duration_s": 0.1, "axes": {"x": {"rig": {"plant": "seed000_x"}}}}


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenarios_load(path):
    scenario = load_scenario(path)
    assert scenario.rigs and scenario.nodes[-1].executable == "rig"


def test_default_scenario_parameters():
    scenario = load_scenario("default")
    rig = scenario.rigs["/x"]
    assert rig.block_size == 30 and rig.sample_time_s == pytest.approx(1 / 30000)
    assert scenario.record and "/x/sensor" in scenario.record_topics()


@pytest.mark.parametrize("mutate, key", [
    (lambda d: d.update(durration_s=1), "durration_s"),
    (lambda d: d.update(duration_s=-1), "duration_s"),
    (lambda d: d.update(duration_s="long"), "duration_s"),
    (lambda d: d.update(seed=-2), "seed"),
    (lambda d: d.update(pacing="warp"), "pacing"),
    (lambda d: d.update(record="yes"), "record"),
    (lambda d: d.update(compose=1), "compose"),
    (lambda d: d.update(axes={}), "axes"),
    (lambda d: d["axes"].update({"1x": {}}), "axes.1x"),
    (lambda d: d["axes"]["x"].update(oracle={}), "axes.x.oracle"),
    (lambda d: d["axes"]["x"]["rig"].update(sample_rate=3), "axes.x.rig.sample_rate"),
    (lambda d: d["axes"]["x"]["rig"].update(sample_rate_hz=-3.0), "axes.x.rig.sample_rate_hz"),
    (lambda d: d["axes"]["x"]["rig"].update(block_size=0), "axes.x.rig.block_size"),
    (lambda d: d["axes"]["x"]["rig"].update(daq={"dac_bitz": 3}), "axes.x.rig.daq.dac_bitz"),
    (lambda d: d["axes"]["x"]["rig"].update(daq={"adc_bits": 64}),
     "axes.x.rig.daq.adc_bits"),
    (lambda d: d["axes"]["x"]["rig"].update(plant=[{"frequency_hz": 1, "zeta": 2,
                                                    "sigma": 1}]), "axes.x.rig.plant[1].zeta"),
    (lambda d: d["axes"]["x"]["rig"].update(plant=[{"freq": 1}]), "axes.x.rig.plant[1].freq"),
    (lambda d: d["axes"]["x"]["rig"].update(plant=5), "plant"),
    (lambda d: d["axes"]["x"]["rig"].update(reference={"kind": "step", "amp": 1}), "amp"),
    (lambda d: d["axes"]["x"]["rig"].update(events=[{"time_s": 0.1, "mass": 1}]), "mass"),
    (lambda d: d["axes"]["x"]["rig"].update(tuning=[1, 2]), "tuning"),
    (lambda d: d["axes"]["x"]["rig"].update(tuning={"k_p": 1.0}), "axes.x.rig.tuning"),
    (lambda d: d["axes"]["x"]["rig"].update(scheme="magic"), "axes.x.rig.scheme"),
])
def test_bad_scenario_names_the_key(mutate, key):
    data = _base()
    mutate(data)
    with pytest.raises(ValueError) as err:
        scenario_from_mapping(data)
    assert key in str(err.value) and "\n" not in str(err.value)


def _axis(**sections):
    return {"duration_s": 0.1, "axes": {"x": {"rig": {"plant": "seed000_x"}, **sections}}}


@pytest.mark.parametrize("data, message", [
    # validated before the preset tuning, which would otherwise complain of its sample time
    (_axis(rig={"plant": "seed000_x", "sample_rate_hz": -30000, "scheme": "irc",
                "tuning": {"tune_for": "seed000_x"}}),
     "axes.x.rig.sample_rate_hz: must be >= 1000 and <= 1e+06, got -30000"),
    (_axis(rig={"block_size": 0}), "axes.x.rig.block_size: must be an integer in 1..100000, "
                                   "got 0"),
    (_axis(rig={"daq": {"dac_bits": 40}}), "axes.x.rig.daq.dac_bits: must be an integer in "
                                           "0..32, got 40"),
    (_axis(rig={"daq": {"dac_min_v": 5.0, "dac_max_v": -5.0}}),
     "axes.x.rig.daq.dac_min_v/dac_max_v: must have min < max, got [5.0, -5.0]"),
    (_axis(rig={"daq": {"anti_aliasing_cutoff_hz": 20000.0}}),
     "axes.x.rig.daq.anti_aliasing_cutoff_hz: must be below the Nyquist frequency 15000 Hz, "
     "got 20000.0"),
    (_axis(rig={"plant": [{"frequency_hz": 500, "zeta": 0.01, "sigma": 2000},
                          {"frequency_hz": 900, "zeta": 2, "sigma": 2000}]}),
     "axes.x.rig.plant[2].zeta: must be > 0 and < 1, got 2"),
    (_axis(rig={"plant": [{"frequency_hz": 500, "sigma": 2000}]}),
     "axes.x.rig.plant[1].zeta: must be a finite number, got None"),
    (_axis(rig={"plant": "seed000_x", "identification_std_v": -1}),
     "axes.x.rig.identification_std_v: must be >= 0, got -1"),
    (_axis(rig={"plant": "seed000_x", "scheme": "irc", "tuning": {"tune_for": "nope"}}),
     "axes.x.rig.tuning.tune_for: plant preset 'nope' not found"),
    (_axis(estimator={"method": "kalman"}),
     "axes.x.estimator.method: must be one of algebraic, delta_rls, ff_rls, rls, vff_rls, "
     "got 'kalman'"),
    (_axis(controller={"max_zeta": 1.5}),
     "axes.x.controller.max_zeta: must be > 0 and < 1, got 1.5"),
    (_axis(controller={"min_frequency_hz": 900.0, "max_frequency_hz": 800.0}),
     "axes.x.controller.min_frequency_hz/max_frequency_hz: must have low < high, "
     "got [900.0, 800.0]"),
    (_axis(supervisor={"observer_weight": 2.0}),
     "axes.x.supervisor.observer_weight: must be > 0 and <= 1, got 2.0"),
])
def test_errors_name_the_key_where_the_scenario_wrote_it(data, message):
    with pytest.raises(ValueError) as err:
        scenario_from_mapping(data)
    assert str(err.value).startswith(message)
    assert "rig parameter" not in str(err.value) and "\n" not in str(err.value)


def test_nodes_take_the_rig_values_they_share():
    data = _axis(rig={"plant": "seed000_x", "sample_rate_hz": 50000,
                      "daq": {"dac_min_v": -5, "dac_max_v": 5}},
                 controller={}, estimator={})
    nodes = {n.name: n.parameters for n in scenario_from_mapping(data).nodes}
    assert nodes["controller"]["sample_rate_hz"] == nodes["estimator"]["sample_rate_hz"] == 50000.0
    assert (nodes["controller"]["dac_min_v"], nodes["controller"]["dac_max_v"]) == (-5.0, 5.0)


@pytest.mark.parametrize("text, why", [("", "empty"), ("axes: [1, 2", "invalid YAML"),
                                       ("- 1\n- 2\n", "not a mapping")])
def test_empty_and_broken_yaml(tmp_path, text, why):
    path = tmp_path / "broken.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match=why):
        load_scenario(path)


def test_missing_scenario_file():
    with pytest.raises(ValueError, match="no such file"):
        load_scenario("no_such_scenario")


def test_two_axes_get_their_own_namespaces_and_seeds():
    data = _base()
    data["axes"]["y"] = {"rig": {"plant": "seed000_y"}}
    scenario = scenario_from_mapping(yaml.safe_load(yaml.safe_dump(data)))
    assert set(scenario.rigs) == {"/x", "/y"}
    seeds = [n.parameters["seed"] for n in scenario.nodes]
    assert len(set(seeds)) == 2


def test_without_recording_waits_for_one_sensor_reader_fewer():
    """As if the file said ``record: false``: no recorder, so the rig does not wait for one."""
    for name in ("default", "two_axes"):
        scenario = load_scenario(name)
        data = yaml.safe_load((config_dir() / "scenarios" / f"{name}.yaml").read_text())
        data["record"] = False
        expected = scenario_from_mapping(data, name)
        stripped = scenario.without_recording()
        assert not stripped.record
        assert [n.parameters for n in stripped.nodes] == [n.parameters for n in expected.nodes]
        assert stripped.rigs == expected.rigs


def test_poedm_threshold_must_match_the_vff_rls_floor():
    """Algorithm 1's L_o0 follows the tracker's lambda floor: derived when not given, an
    unequal pair refused in one line naming the supervisor's key."""
    axis = {"rig": {}, "estimator": {"method": "vff_rls"}, "supervisor": {}}
    scenario = scenario_from_mapping({"axes": {"x": axis}})
    supervisor = next(n for n in scenario.nodes if n.name == "supervisor")
    assert supervisor.parameters["lambda_min"] == 0.99
    axis["supervisor"] = {"lambda_min": 0.98}
    with pytest.raises(ValueError, match=r"^axes\.x\.supervisor: .*lambda_min.*0\.98"):
        scenario_from_mapping({"axes": {"x": axis}})


def _stage_scenario(**stage):
    return {"stages": {"xy": {"axes": ["x", "y"], **stage}},
            "axes": {"x": {"rig": {"plant": "seed000_x"}}, "y": {"rig": {"plant": "seed000_y"}}}}


def test_a_stage_is_one_rig_carrying_its_axes():
    scenario = scenario_from_mapping(_stage_scenario(
        couplings=[{"from": "x", "to": "y", "gain_db": -30}], grating={"pitch": 1.0}))
    rigs = [n for n in scenario.nodes if n.executable == "rig"]
    assert [(n.namespace, n.parameters["axes"]) for n in rigs] == [("/xy", ["x", "y"])]
    assert rigs[0].parameters["y.plant_preset"] == "seed000_y"
    assert scenario.stages == {"/xy": ("/x", "/y")} and scenario.scans == ("/xy",)
    assert scenario.groups == ["/xy"] and scenario.group_of("/y") == "/xy"
    assert "/xy/scan" in scenario.record_topics() and "/y/sensor" in scenario.record_topics()
    assert set(scenario.rigs) == {"/x", "/y"}


def test_a_stage_preset_gives_the_axes_their_front_end_and_couplings():
    scenario = scenario_from_mapping({
        "stages": {"s": {"preset": "seed000_xy_piezo", "axes": ["a", "b"]}},
        "axes": {"a": {"rig": {}}, "b": {"rig": {"hysteresis": {"loop_width": 0.05}}}}})
    assert scenario.rigs["/a"].hysteresis.loop_width == 0.12     # the preset's
    assert scenario.rigs["/b"].hysteresis.loop_width == 0.05     # the scenario's wins
    assert scenario.rigs["/b"].plant.modes[0].omega_n_rad_s == pytest.approx(2 * 3.14159 * 505,
                                                                            rel=1e-3)
    rig = next(n for n in scenario.nodes if n.executable == "rig")
    assert '"from": "a", "to": "b"' in rig.parameters["couplings"]


@pytest.mark.parametrize("change, message", [
    (lambda d: d["axes"]["y"]["rig"].update(sample_rate_hz=20000),
     "stages.xy: axes x and y differ in sample_rate_hz"),
    (lambda d: d["stages"]["xy"].update(axes=["x"]), "stages.xy.axes: a stage carries two"),
    (lambda d: d["stages"]["xy"].update(axes=["x", "z"]), "'z' is not an axis"),
    (lambda d: d["stages"].update(uv={"axes": ["x", "y"]}), "is carried by stage xy already"),
    (lambda d: d["stages"]["xy"].update(couplings=[{"from": "x", "to": "y", "gain_db": 3}]),
     "stages.xy.couplings: couplings[1].gain_db"),
    (lambda d: d["stages"]["xy"].update(preset="no_such_stage"), "no stage preset"),
    (lambda d: d["axes"]["x"]["rig"].update(hysteresis={"loop_width": 0.7}),
     "axes.x.rig.hysteresis.loop_width"),
    (lambda d: d["axes"]["x"]["rig"].update(creep={"speed": 1}), "axes.x.rig.creep.speed"),
])
def test_bad_stages_are_refused_where_the_scenario_wrote_them(change, message):
    data = _stage_scenario()
    change(data)
    with pytest.raises(ValueError) as err:
        scenario_from_mapping(data)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize("name", ["hysteresis_open_vs_closed", "creep_step", "raster",
                                  "raster_payload"])
def test_the_piezo_scenarios_load(name):
    scenario = load_scenario(name)
    assert all(r.hysteresis is not None and r.creep is not None
               for r in scenario.rigs.values())


def test_stage_axes_agree_on_what_they_leave_at_its_default():
    data = _stage_scenario()
    data["axes"]["x"]["rig"]["sample_rate_hz"] = 30000       # the default, written once
    assert scenario_from_mapping(data).stages == {"/xy": ("/x", "/y")}


def test_a_preset_section_merges_key_by_key():
    scenario = scenario_from_mapping({
        "stages": {"s": {"preset": "seed003_xy_piezo", "axes": ["a", "b"]}},
        "axes": {"a": {"rig": {"sample_rate_hz": 50000, "daq": {"sensor_noise_std_v": 1e-4},
                               "hysteresis": {"feedforward": True}}},
                 "b": {"rig": {"sample_rate_hz": 50000}}}})
    a = scenario.rigs["/a"]
    assert a.daq.sensor_noise_std_v == 1e-4 and a.daq.anti_aliasing_cutoff_hz == 849.8
    assert a.hysteresis.loop_width == 0.12 and a.hysteresis_feedforward


def test_a_hysteretic_stages_controller_allows_for_its_sigma_error():
    """The controller of an axis with hysteresis checks and designs over the sigma interval
    its stage leaves a linear estimate (``Hysteresis.sigma_tolerance``); one on a linear stage
    keeps the default 0, and its parameters are as before. A value the scenario writes wins."""
    from nanopos_plant.hysteresis import Hysteresis

    def controller(scenario, namespace="/x"):
        return next(n for n in scenario.nodes
                    if n.name == "controller" and n.namespace == namespace).parameters

    expected = Hysteresis(loop_width=0.12).sigma_tolerance()
    assert controller(load_scenario("raster_payload"))["sigma_tolerance"] == \
        pytest.approx(expected)
    assert "sigma_tolerance" not in controller(load_scenario("default"))
    data = yaml.safe_load((config_dir() / "scenarios" / "raster_payload.yaml").read_text())
    data["axes"]["x"]["controller"]["sigma_tolerance"] = 0.05
    assert controller(scenario_from_mapping(data))["sigma_tolerance"] == 0.05
