"""``nanopos identify`` on a recording of the chirp scenario, made in process (the pipeline's
open-loop run, written block by block with ``BagWriter``): the fit recovers the stage the
rig simulated, and bad input gets a one-line error."""
import io
import math

import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")

from nanopos_bringup.bag import BagWriter  # noqa: E402
from nanopos_bringup.pipeline import run_stale  # noqa: E402
from nanopos_bringup.scenario import load_scenario  # noqa: E402
from nanopos_bringup.stage_identification import identify_recording  # noqa: E402
from nanopos_interfaces.msg import ModalParameters, SensorBlock  # noqa: E402


@pytest.fixture(scope="module")
def chirp_run(tmp_path_factory):
    scenario = load_scenario("chirp")
    rig = scenario.rigs["/x"]
    run = run_stale(scenario)
    folder = tmp_path_factory.mktemp("chirp") / "bag"
    writer = BagWriter(folder)
    writer.add_topic("/x/sensor", "nanopos_interfaces/msg/SensorBlock")
    writer.add_topic("/x/truth", "nanopos_interfaces/msg/ModalParameters")
    omega, zeta, sigma = rig.plant.arrays()
    writer.write("/x/truth", rclpy_serialization.serialize_message(ModalParameters(
        omega_n_rad_s=list(omega), zeta=list(zeta), sigma=list(sigma), reason="initial")), 0)
    n = rig.block_size
    for k in range(run.sensor_v.size // n):
        block = slice(k * n, (k + 1) * n)
        msg = SensorBlock(block=k, first_sample=k * n, sample_time_s=rig.sample_time_s,
                          reference=run.reference[block].tolist(),
                          actuator_v=run.actuator_v[block].tolist(),
                          sensor_v=run.sensor_v[block].tolist())
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(k * n * 50_000, 10**9)
        writer.write("/x/sensor", rclpy_serialization.serialize_message(msg), 0)
    writer.close()
    return folder, rig.plant


def test_the_fit_recovers_the_simulated_stage(chirp_run):
    folder, plant = chirp_run
    out = io.StringIO()
    assert identify_recording(folder, out=out) == 0
    text = out.getvalue()
    assert "4 modes fitted over 10-1800 Hz" in text and "recorded truth" in text
    rows = [line.split() for line in text.splitlines()[2:]]
    for row, mode in zip(rows[:3], plant.modes[:3]):      # modes 1-3 lie in the sweep
        f_hz, zeta, sigma = (float(v) for v in row[1:4])
        assert f_hz == pytest.approx(mode.omega_n_rad_s / (2 * math.pi), rel=2e-3)
        assert sigma == pytest.approx(mode.sigma, rel=0.05)
        assert zeta == pytest.approx(mode.zeta, rel=0.5)
        assert float(row[5]) == pytest.approx(mode.omega_n_rad_s / (2 * math.pi), abs=0.01)


def test_bad_input_is_one_line(chirp_run, tmp_path):
    folder, _ = chirp_run
    with pytest.raises(ValueError, match="no /y/sensor blocks"):
        identify_recording(folder, namespace="/y", out=io.StringIO())
    with pytest.raises(ValueError, match="--segment 60 s"):
        identify_recording(folder, segment_s=60.0, out=io.StringIO())
