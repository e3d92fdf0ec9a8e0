"""A rig carrying a stage of two coupled axes, launched as users launch it: each axis publishes
under its own namespace with its own peers, the stage's scan is recorded whole, the rig's
parameters are named per axis, and the report images the scan."""
import pathlib

import numpy as np
import pytest

from nanopos_bringup.launch import launch
from nanopos_bringup.recording import read_recording
from nanopos_bringup.report import make_report
from nanopos_bringup.scenario import load_scenario

pytestmark = [pytest.mark.graph, pytest.mark.timeout(300)]


@pytest.fixture(scope="module")
def stage_run(tmp_path_factory):
    import os

    run_dir = tmp_path_factory.mktemp("stage") / "raster_payload"
    summary = launch(load_scenario("raster_payload"), duration_s=0.5, run_dir=run_dir,
                     domain_id=60 + os.getpid() % 10, out=None)
    return summary, run_dir


def test_each_axis_publishes_under_its_namespace_and_is_recorded_whole(stage_run):
    summary, _ = stage_run
    assert summary.ok, summary.format()
    assert set(summary.axes) == {"/x", "/y"}
    for namespace in ("/x", "/y"):
        assert summary.axes[namespace].blocks == 500 and summary.axes[namespace].continuous
    assert summary.messages["/xy/scan"] == 500
    assert summary.messages["/x/estimate"] == 500       # x's estimator answered every block
    assert "/y/estimate" not in summary.messages        # y has no estimator


def test_the_scan_is_the_grating_at_the_true_position(stage_run):
    summary, _ = stage_run
    recording = read_recording(summary.bag_dir)
    scan = recording.scans["/xy"]
    assert scan.axes == ("/x", "/y") and scan.height.size == 500 * 30
    assert set(np.unique(scan.height)) == {0.0, 1.0}
    x = recording.axes["/x"]
    # the sensor sees the true position (gain 1) plus its 1e-4 V noise and 16-bit steps
    assert np.sqrt(np.mean((x.sensor_v - scan.position[0]) ** 2)) < 1e-3


def test_the_scan_decodes_from_its_cdr_bytes_as_mcap_ros2_decodes_it(stage_run):
    summary, _ = stage_run
    fast, slow = (read_recording(summary.bag_dir, fast=f).scans["/xy"] for f in (True, False))
    assert fast.axes == slow.axes and fast.first_sample == slow.first_sample
    assert np.array_equal(fast.height, slow.height)
    assert np.array_equal(fast.position, slow.position)


def test_the_rig_names_its_parameters_per_axis(stage_run):
    _, run_dir = stage_run
    text = (pathlib.Path(run_dir) / "params" / "xy.rig.yaml").read_text()
    assert "x.scheme: irc" in text and "y.plant_preset: seed000_y" in text
    assert '- "y"' in text      # an axis named y stays a string for rcl's parser


def test_the_report_images_the_scan(stage_run, tmp_path):
    summary, _ = stage_run
    report = make_report(summary.bag_dir.parent, tmp_path)
    assert "xy_raster" in report.figures and report.figures["xy_raster"].stat().st_size > 10000
    assert "## Raster scans" in report.markdown_path.read_text()


def test_a_payload_during_a_scan_is_identified_and_retuned_online(tmp_path):
    """raster_payload with its change and identification moved early (0.4 s and 0.45 s of a
    1.2 s scan): the supervisor leaves closed loop when asked, the tracker identifies the new
    mode in open loop, the controller retunes from those estimates only, the loop closes
    again, and the report images the rows before the change and after the identification."""
    import os

    import yaml

    from nanopos_bringup.report_raster import stage_scans
    from nanopos_bringup.run_parameters import read_run_parameters
    from nanopos_bringup.scenario import scenario_from_mapping
    from nanopos_common.paths import config_dir

    data = yaml.safe_load((config_dir() / "scenarios" / "raster_payload.yaml").read_text())
    x = data["axes"]["x"]
    x["rig"]["events"][0]["time_s"] = 0.4
    x["supervisor"]["identify_at_s"] = [0.45]
    summary = launch(scenario_from_mapping(data, "raster_payload_early"), duration_s=1.2,
                     run_dir=tmp_path / "run", domain_id=70 + os.getpid() % 10, out=None)
    assert summary.ok, summary.format()
    axis = read_recording(summary.bag_dir).axes["/x"]
    switches = [(m.time_s, m.mode, m.reason) for m in axis.modes if m.reason]
    assert [mode for _, mode, _ in switches] == [1, 0], switches
    assert "scheduled at 0.45 s" in switches[0][2] and switches[0][0] == pytest.approx(0.45)
    accepted = [t for t in axis.tunings if t.accepted]
    assert accepted and all(t.estimate.mode == 1 for t in accepted)   # identification only
    f1_hz = accepted[-1].estimate.omega_n_rad_s / (2 * np.pi)
    assert f1_hz == pytest.approx(505.0, rel=0.02)
    assert switches[0][0] < accepted[0].time_s < switches[1][0]
    _, params = read_run_parameters(tmp_path / "run")
    (scan,) = stage_scans(read_recording(summary.bag_dir), params)
    before, after = scan.phases
    assert before.label.startswith("before the change at 0.4 s") and before.rows.stop >= 1
    assert "after the" in after.label and after.rows.start > before.rows.stop
    assert np.isfinite([before.image_rms_error, after.image_rms_error]).all()
