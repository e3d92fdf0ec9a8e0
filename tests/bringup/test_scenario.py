"""Scenario files: the shipped ones load, every bad key or value is refused by name."""
import pathlib

import pytest
import yaml

from nanopos_bringup.scenario import load_scenario, scenario_from_mapping
from nanopos_plant.presets import config_dir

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
    (lambda d: d["axes"]["x"]["rig"].update(sample_rate_hz=-3.0), "sample_rate_hz"),
    (lambda d: d["axes"]["x"]["rig"].update(block_size=0), "block_size"),
    (lambda d: d["axes"]["x"]["rig"].update(daq={"dac_bitz": 3}), "axes.x.rig.daq.dac_bitz"),
    (lambda d: d["axes"]["x"]["rig"].update(daq={"adc_bits": 64}), "adc_bits"),
    (lambda d: d["axes"]["x"]["rig"].update(plant=[{"frequency_hz": 1, "zeta": 2,
                                                    "sigma": 1}]), "zeta"),
    (lambda d: d["axes"]["x"]["rig"].update(plant=[{"freq": 1}]), "axes.x.rig.plant[1].freq"),
    (lambda d: d["axes"]["x"]["rig"].update(plant=5), "plant"),
    (lambda d: d["axes"]["x"]["rig"].update(reference={"kind": "step", "amp": 1}), "amp"),
    (lambda d: d["axes"]["x"]["rig"].update(events=[{"time_s": 0.1, "mass": 1}]), "mass"),
    (lambda d: d["axes"]["x"]["rig"].update(tuning=[1, 2]), "tuning"),
    (lambda d: d["axes"]["x"]["rig"].update(tuning={"k_p": 1.0}), "tuning"),
    (lambda d: d["axes"]["x"]["rig"].update(scheme="magic"), "scheme"),
])
def test_bad_scenario_names_the_key(mutate, key):
    data = _base()
    mutate(data)
    with pytest.raises(ValueError) as err:
        scenario_from_mapping(data)
    assert key in str(err.value) and "\n" not in str(err.value)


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
