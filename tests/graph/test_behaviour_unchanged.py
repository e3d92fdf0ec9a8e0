"""A refactoring changes no behaviour: a lockstep recording of every scenario equals the one kept
in ``tests/data/recordings/``, message for message (sample arrays, estimates, tunings, modes,
truth).

The kept recordings were made with the scenarios' fixed seeds before the house redesign
(issue 16), which left them unchanged; ``poedm`` was re-recorded after it for the POEDM's
bumpless switch back to closed loop (issue 15: the notch law resumes at the reference instead
of with its set-aside history, so its samples after the switch back differ). They are reduced
to their content by ``fingerprint``: for each topic, every field of
every message in order. Wall-clock topics (``diagnostics``, ``rosout``, parameter events) are
left out. Numbers are compared to 1e-12 relative, so that a machine whose LAPACK rounds the
last bit of the chain's matrix exponential differently still passes; counts, texts, flags
and integers are compared exactly.

To record a new reference after a change that is meant to change behaviour, run
``NANOPOS_WRITE_RECORDINGS=1 bash scripts/test.sh tests/graph/test_behaviour_unchanged.py``
and say why in the commit.
"""
import json
import os
import pathlib

import numpy as np
import pytest
import yaml

from nanopos_bringup.bag import BagReader
from nanopos_bringup.launch import launch
from nanopos_bringup.scenario import load_scenario
from nanopos_common.paths import config_dir

pytestmark = [pytest.mark.graph, pytest.mark.timeout(300)]

KEPT = pathlib.Path(__file__).resolve().parent.parent / "data" / "recordings"
# the scenarios of the reference, each cut to a duration that holds its payload events and
# the retunes that follow them
SCENARIOS = {"default": 0.13, "payload_up": 0.13, "payload_down": 0.13, "estimator_step": 0.07,
             "pi2_windup": 0.05, "poedm": 2.3, "two_axes": 0.05, "chirp": 0.03}
# POEDM's resonance drop is moved from 6 s to 0.6 s, so that the supervisor leaves the loop,
# identifies and closes it again within the cut
POEDM_EVENT_S = 0.6
SKIPPED_TOPICS = ("diagnostics", "rosout", "parameter_events")
SHARED_TOPICS = ("/clock.",)   # published by every rig of a run
RELATIVE_TOLERANCE = 1e-12


def _flatten(prefix: str, value, numbers: dict, texts: dict) -> None:
    if hasattr(value, "__slots__") or hasattr(value, "get_fields_and_field_types"):
        fields = getattr(value, "__slots__", None) or list(value.get_fields_and_field_types())
        for name in fields:
            _flatten(f"{prefix}.{name.lstrip('_')}", getattr(value, name), numbers, texts)
    elif isinstance(value, (str, bool)):
        texts.setdefault(prefix, []).append(value)
    elif isinstance(value, (int, float)):
        numbers.setdefault(prefix, []).append(float(value))
    elif isinstance(value, (list, tuple)) and all(isinstance(item, str) for item in value):
        texts.setdefault(prefix, []).append(list(value))
    else:
        array = np.asarray(value, dtype=float).ravel()
        numbers.setdefault(prefix, []).extend(array.tolist())
        texts.setdefault(prefix + "#len", []).append(str(array.size))


def fingerprint(recording: pathlib.Path) -> tuple[dict[str, np.ndarray], dict[str, list]]:
    """Every field of every message of the recording, per topic and field path, in order."""
    numbers: dict = {}
    texts: dict = {}
    for topic, decoded, _ in _messages(recording):
        if topic.rsplit("/", 1)[-1] in SKIPPED_TOPICS:
            continue
        texts.setdefault(topic + "#count", [0])[0] += 1
        _flatten(topic, decoded, numbers, texts)
    return {k: np.asarray(v) for k, v in numbers.items()}, texts


def _messages(recording: pathlib.Path):
    reader = BagReader(recording)
    for item in reader.messages():
        yield item[0], item[3], None


def _save(name: str, numbers, texts) -> None:
    KEPT.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(KEPT / f"{name}.npz", **numbers)
    (KEPT / f"{name}.json").write_text(json.dumps(texts, indent=0, sort_keys=True) + "\n")


def _load(name: str):
    with np.load(KEPT / f"{name}.npz") as data:
        numbers = {k: data[k] for k in data.files}
    return numbers, json.loads((KEPT / f"{name}.json").read_text())


def _scenario(name: str, folder: pathlib.Path):
    if name != "poedm":
        return load_scenario(name)
    text = yaml.safe_load((config_dir() / "scenarios" / "poedm.yaml").read_text())
    text["axes"]["x"]["rig"]["events"][0]["time_s"] = POEDM_EVENT_S
    path = folder / "poedm.yaml"
    path.write_text(yaml.safe_dump(text))
    return load_scenario(str(path))


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_recording_equals_the_kept_one(name, tmp_path, ros_env):
    summary = launch(_scenario(name, tmp_path), duration_s=SCENARIOS[name], run_dir=tmp_path / name,
                     domain_id=int(ros_env["ROS_DOMAIN_ID"]), out=None)
    assert summary.ok, summary.format()
    numbers, texts = fingerprint(pathlib.Path(summary.bag_dir))
    if os.environ.get("NANOPOS_WRITE_RECORDINGS") == "1":
        _save(name, numbers, texts)
        pytest.skip(f"kept recording of {name} written")
    kept_numbers, kept_texts = _load(name)
    assert sorted(texts) == sorted(kept_texts), "the recorded topics or fields differ"
    for key in kept_texts:
        assert texts[key] == kept_texts[key], f"{key} differs"
    assert sorted(numbers) == sorted(kept_numbers), "the recorded numeric fields differ"
    for key, kept in kept_numbers.items():
        got = numbers[key]
        if key.startswith(SHARED_TOPICS):   # several rigs publish it: their order is the race's
            got, kept = _times(numbers, key), _times(kept_numbers, key)
        np.testing.assert_allclose(got, kept, rtol=RELATIVE_TOLERANCE, atol=0, err_msg=key)


def _times(numbers, key: str) -> np.ndarray:
    """A shared topic's stamps as sorted seconds (its messages in any order)."""
    topic = key.split(".", 1)[0]
    return np.sort(numbers[f"{topic}.clock.sec"] + 1e-9 * numbers[f"{topic}.clock.nanosec"])
