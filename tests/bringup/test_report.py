"""``nanopos report`` on small synthetic recordings written with ``BagWriter``: a 0.5 s open-loop
run of a two-mode plant (exact zero-order-hold response) driven by a 100 -> 3000 Hz chirp, with
estimates, tunings (accepted and refused), a payload event and a supervisor mode switch whose
values are known, so that every number the report states can be checked; a copy cut in the
middle; bad inputs; the three forms of a recording's path (run folder, recording folder,
.mcap file); the figures' units and legends. Chirp detection on analytic references is
``tests/plant/test_frf.py``."""
import math
import pathlib

import numpy as np
import pytest
import yaml
from scipy import signal

from nanopos_controller.metrics import iae, ise, itae, max_abs, rms
from nanopos_plant.modal import ModalPlant, Mode, payload_scaled
from nanopos_plant.reference import Chirp

serialization = pytest.importorskip(
    "rclpy.serialization", reason="rclpy is not importable: source scripts/env.sh")
msgs = pytest.importorskip(
    "nanopos_interfaces.msg",
    reason="nanopos_interfaces is not importable: source scripts/env.sh (colcon-built workspace)")

from builtin_interfaces.msg import Time  # noqa: E402  (after the skip above)
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from std_msgs.msg import Header  # noqa: E402

from nanopos_bringup import plots  # noqa: E402
from nanopos_bringup.bag import BagWriter  # noqa: E402
from nanopos_bringup.cli import build_parser  # noqa: E402
from nanopos_bringup.report import make_report  # noqa: E402
from nanopos_bringup.scenario import scenario_from_mapping  # noqa: E402

TS_S = 1.0 / 30000.0
BLOCK = 30
BLOCKS = 500
CHIRP = Chirp(0.1, 100.0, 3000.0, 0.2, start_s=0.02)
PLANT = ModalPlant((Mode(2 * math.pi * 716.2, 0.011, 3200.0),
                    Mode(2 * math.pi * 2325.0, 0.005, 1200.0)))
PAYLOAD_BLOCK = 350
PLANT_AFTER = PLANT.with_mode(0, payload_scaled(PLANT.modes[0], (505.0 / 716.2) ** 2))
CONVERGED = {10: (1.01, 1.10, 0.995), 50: (1.01, 1.10, 0.995), 100: (1.01, 1.10, 0.995),
             360: (0.98, 1.0, 1.0)}        # block: f1, zeta, sigma as multiples of the truth
GAINS = ["k_d", "d", "k_t", "sample_time_s"]
TUNINGS = {10: (True, [8700.0, -0.73, 420.0, TS_S], "retuned from f1 723.4 Hz"),
           50: (False, [], "rate limit: last retune 0.0400 s ago"),
           100: (False, [9100.0, -0.70, 450.0, TS_S], "unstable: modulus margin 0.010 < 0.05"),
           360: (True, [6100.0, -0.735, 290.0, TS_S], "retuned from f1 494.9 Hz")}
MODE_BLOCKS = {400: (1, "excitation too low"), 410: (0, "identified")}
SCENARIO = {
    "description": "synthetic open-loop chirp for the report tests", "duration_s": 0.5,
    "seed": 7, "pacing": "lockstep",
    "axes": {"x": {"rig": {
        "plant": [{"frequency_hz": 716.2, "zeta": 0.011, "sigma": 3200.0},
                  {"frequency_hz": 2325.0, "zeta": 0.005, "sigma": 1200.0}],
        "reference": {"kind": "chirp", "amplitude_v": 0.1, "start_hz": 100.0,
                      "stop_hz": 3000.0, "duration_s": 0.2, "start_s": 0.02},
        "events": [{"time_s": 0.35, "first_mode_frequency_hz": 505.0}],
        "scheme": "open_loop", "tuning": {"k_ff": 1.0}},
        "estimator": {"method": "algebraic"}}}}


def _stamp(time_s: float) -> Time:
    ns = int(round(time_s * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def _respond(u: np.ndarray) -> np.ndarray:
    """The plant's exact zero-order-hold response, the payload applied at its block with the
    modal state kept."""
    y = np.empty_like(u)
    x = np.zeros(2 * PLANT.n_modes)
    change = PAYLOAD_BLOCK * BLOCK
    for plant, part in ((PLANT, slice(0, change)), (PLANT_AFTER, slice(change, u.size))):
        a, b, c = plant.state_space()
        ad, bd, _, _, _ = signal.cont2discrete((a, b, c, np.zeros((1, 1))), TS_S)
        for k in range(part.start, part.stop):
            y[k] = c[0] @ x
            x = ad @ x + bd[:, 0] * u[k]
    return y + np.random.default_rng(3).normal(0.0, 1e-5, u.size)


def _signals():
    t = np.arange(BLOCKS * BLOCK) * TS_S
    r = CHIRP.evaluate(t)
    return r, r.copy(), _respond(r)


def _header(time_s: float) -> Header:
    return Header(stamp=_stamp(time_s), frame_id="/x")


def _truth(block: int, plant: ModalPlant, reason: str):
    w, z, s = plant.arrays()
    return msgs.ModalParameters(
        header=_header(block * BLOCK * TS_S), first_sample=block * BLOCK,
        omega_n_rad_s=w.tolist(), zeta=z.tolist(), sigma=s.tolist(),
        static_gain=plant.static_gain, reason=reason)


def _estimate(k: int):
    truth = (PLANT if k < PAYLOAD_BLOCK else PLANT_AFTER).modes[0]
    f, z, s = CONVERGED.get(k, (0.5, 3.0, 0.2))
    return msgs.ParameterEstimate(
        header=_header((k + 1) * BLOCK * TS_S), block=k, method="algebraic",
        converged=k in CONVERGED, omega_n_rad_s=truth.omega_n_rad_s * f, zeta=truth.zeta * z,
        sigma=truth.sigma * s, convergence_ratio=0.001 if k in CONVERGED else 0.5,
        operation_time_s=0.003 if k in CONVERGED else 0.0, restarts=k // 100,
        forgetting_factor=1.0, reason="")


def _rig_status(k: int):
    sim_s = (k + 1) * BLOCK * TS_S
    values = {"sim_time_s": f"{sim_s:.6f}", "wall_time_s": f"{2 * sim_s:.3f}",
              "real_time_factor": "0.500", "deadline_misses": "3" if k == BLOCKS - 1 else "0",
              "lockstep_wait_s": "0.100", "peer_timeouts": "0"}
    return DiagnosticArray(header=_header(sim_s), status=[DiagnosticStatus(
        level=b"\x00", name="/x/rig", message="running",
        values=[KeyValue(key=key, value=v) for key, v in values.items()])])


def _messages(k: int, r, u, y, mode: int):
    """The messages of block ``k`` in the order the graph publishes them."""
    t0 = k * BLOCK * TS_S
    block = slice(k * BLOCK, (k + 1) * BLOCK)
    out = [("/clock", Clock(clock=_stamp(t0)))]
    if k in (0, PAYLOAD_BLOCK):
        plant, reason = ((PLANT, "initial") if k == 0 else
                         (PLANT_AFTER, "payload event at 0.35 s: mass added on modes [1]"))
        out.append(("/x/truth", _truth(k, plant, reason)))
    out.append(("/x/sensor", msgs.SensorBlock(
        header=_header(t0), block=k, first_sample=k * BLOCK, sample_time_s=TS_S, mode=mode,
        scheme="open_loop", reference=r[block].tolist(), actuator_v=u[block].tolist(),
        sensor_v=y[block].tolist())))
    out.append(("/x/scalars", msgs.BlockScalars(    # a topic the report has no use for
        header=_header(t0 + (BLOCK - 1) * TS_S), block=k, reference_v=r[block][-1],
        actuator_v=u[block][-1], sensor_v=y[block][-1],
        tracking_error_v=y[block][-1] - r[block][-1])))
    out.append(("/x/estimate", _estimate(k)))
    if k in TUNINGS:
        accepted, values, reason = TUNINGS[k]
        out.append(("/x/tuning", msgs.ControllerTuning(
            header=_header((k + 1) * BLOCK * TS_S), block=k, scheme="irc", accepted=accepted,
            reason=reason, names=GAINS if values else [], values=values,
            estimate=_estimate(k))))
    if k in MODE_BLOCKS:
        mode_to, reason = MODE_BLOCKS[k]
        out.append(("/x/mode", msgs.SupervisorMode(
            header=_header((k + 1) * BLOCK * TS_S), block=k, mode=mode_to,
            closed_loop_observer=0.2, open_loop_observer=0.01, identification_std_v=0.01,
            reason=reason)))
    if k % 100 == 99:
        out.append(("/x/diagnostics", _rig_status(k)))
    return out


TYPES = {"/clock": "rosgraph_msgs/msg/Clock",
         "/x/sensor": "nanopos_interfaces/msg/SensorBlock",
         "/x/scalars": "nanopos_interfaces/msg/BlockScalars",
         "/x/truth": "nanopos_interfaces/msg/ModalParameters",
         "/x/estimate": "nanopos_interfaces/msg/ParameterEstimate",
         "/x/tuning": "nanopos_interfaces/msg/ControllerTuning",
         "/x/mode": "nanopos_interfaces/msg/SupervisorMode",
         "/x/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"}


def _write_recording(bag_dir: pathlib.Path, r, u, y, blocks: int = BLOCKS) -> dict:
    writer = BagWriter(bag_dir)
    for topic, type_name in TYPES.items():
        writer.add_topic(topic, type_name)
    mode = 0
    for k in range(blocks):
        if k - 1 in MODE_BLOCKS:
            mode = MODE_BLOCKS[k - 1][0]       # the rig applies it at the next block
        for topic, message in _messages(k, r, u, y, mode):
            writer.write(topic, serialization.serialize_message(message), k * 1_000_000)
    writer.close()
    return {t.name: t.count for t in writer.topics.values()}


def _write_params(run_dir: pathlib.Path, config: pathlib.Path) -> None:
    """The scenario in a config folder of its own and the node parameters files the launcher
    would have written for it."""
    (config / "scenarios").mkdir(parents=True)
    (config / "plants").mkdir()
    (config / "scenarios" / "synthetic_chirp.yaml").write_text(yaml.safe_dump(SCENARIO))
    (run_dir / "params").mkdir(parents=True)
    for node in scenario_from_mapping(SCENARIO, "synthetic_chirp").nodes:
        fqn = f"{node.namespace}/{node.name}"
        (run_dir / "params" / f"{fqn.strip('/').replace('/', '.')}.yaml").write_text(
            yaml.safe_dump({fqn: {"ros__parameters": dict(node.parameters)}}))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("report")
    run_dir = root / "synthetic"
    r, u, y = _signals()
    counts = _write_recording(run_dir / "bag", r, u, y)
    _write_params(run_dir, root / "config")
    lines = []
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("NANOPOS_CONFIG", str(root / "config"))
        report = make_report(run_dir, progress=lines.append)
    return {"dir": run_dir, "report": report, "text": report.markdown_path.read_text(),
            "counts": counts, "signals": (r, u, y), "progress": lines}


def test_writes_markdown_and_every_figure_into_run_report(run):
    report = run["report"]
    assert report.markdown_path == run["dir"] / "report" / "report.md"
    assert set(report.figures) == {"x_traces", "x_estimates", "x_gains", "x_tracking",
                                   "x_frf"}
    for name, path in report.figures.items():
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert f"]({name}.png)" in run["text"]
    assert run["progress"][0].startswith("report: reading")
    assert any("plotting frf" in line for line in run["progress"])


def test_states_scenario_duration_real_time_factor_and_counts(run):
    text, axis = run["text"], run["report"].axes["/x"]
    assert "scenario `synthetic_chirp`" in text
    assert axis.duration_s == pytest.approx(0.5)
    assert axis.real_time_factor == pytest.approx(0.5) and axis.deadline_misses == 3
    assert "real-time factor 0.5 " in text and "3 deadline misses" in text
    assert "1.00 s wall" in text
    for topic, count in run["counts"].items():
        assert f"| `{topic}` | {count} |" in text
    assert run["report"].complete and "The file is complete" in text


def test_estimates_against_the_truth_with_errors(run):
    axis = run["report"].axes["/x"]
    assert [e.block for e in axis.estimates] == sorted(CONVERGED)
    first, last = axis.estimates[0], axis.estimates[-1]
    assert first.f1_error_pct == pytest.approx(1.0)
    assert first.zeta_error_pct == pytest.approx(10.0)
    assert first.sigma_error_pct == pytest.approx(-0.5)
    assert last.true_f1_hz == pytest.approx(505.0) and last.f1_error_pct == pytest.approx(-2.0)
    assert axis.estimates_total == BLOCKS and axis.restarts == 4
    assert "| 0.0110 | 10 | 723.36 | 716.20 | +1.00 |" in run["text"]
    assert "operation time: min 3.00 ms, median 3.00 ms, max 3.00 ms" in run["text"]
    assert "first after 11.0 ms (-2.00 % in f1)" in run["text"]


def test_every_tuning_and_refusal_is_listed(run):
    axis, text = run["report"].axes["/x"], run["text"]
    assert [(t.block, t.accepted) for t in axis.tunings] == [
        (k, v[0]) for k, v in sorted(TUNINGS.items())]
    for _, _, reason in TUNINGS.values():
        assert reason in text
    assert "2 accepted, 2 refused" in text
    assert "the same in every tuning: sample_time_s = 3.333e-05 s" in text
    assert "| REFUSED | 723.4 | k_d 9100, d -0.7, k_t 450 |" in text


def test_mode_switches_from_the_supervisor_and_the_rig(run):
    switches = run["report"].axes["/x"].mode_switches
    assert [(s.source, s.block) for s in switches] == [
        ("supervisor", 400), ("rig", 401), ("supervisor", 410), ("rig", 411)]
    assert "closed loop -> open-loop identification" in switches[0].change
    assert switches[0].reason == "excitation too low"
    assert "mode open-loop identification -> closed loop" in run["text"]


def test_tracking_metrics_are_those_of_the_metrics_module(run):
    r, _, y = run["signals"]
    e = y - r
    whole, before, after = run["report"].axes["/x"].tracking
    assert whole.ise_v2_s == pytest.approx(ise(e, TS_S))
    assert whole.iae_v_s == pytest.approx(iae(e, TS_S))
    assert whole.itae_v_s2 == pytest.approx(itae(e, TS_S))
    assert (whole.rms_v, whole.max_abs_v) == pytest.approx((rms(e), max_abs(e)))
    change = PAYLOAD_BLOCK * BLOCK
    assert (before.start_s, before.stop_s) == pytest.approx((0.0, 0.35))
    assert after.itae_v_s2 == pytest.approx(itae(e[change:], TS_S))   # time from 0.35 s
    assert "| plant 2: f1 505.0 Hz | 0.3500-0.5000 |" in run["text"]


def test_chirp_found_and_its_frf_matches_the_truth_model(run):
    (frf,) = run["report"].axes["/x"].frfs
    segment = frf.segment
    assert segment.start * TS_S == pytest.approx(0.02, abs=1e-4)
    assert segment.stop * TS_S == pytest.approx(0.22, abs=1e-3)
    rate_hz_s = (CHIRP.stop_hz - CHIRP.start_hz) / CHIRP.duration_s
    first_period_s = (math.sqrt(CHIRP.start_hz**2 + 2 * rate_hz_s) - CHIRP.start_hz) / rate_hz_s
    assert segment.start_hz == pytest.approx(1 / first_period_s, rel=0.01)
    assert 2900.0 < segment.stop_hz <= 3000.0
    assert not frf.plant_changed and frf.truth.reason == "initial"
    assert frf.peak_hz == pytest.approx(716.2, rel=0.01)
    assert frf.magnitude_error_db < 0.2 and frf.phase_error_deg < 2.0
    assert "truth f1 716.2 Hz" in run["text"]


def test_shows_the_node_parameters(run):
    assert "## Node parameters" in run["text"] and "`x.rig.yaml`:" in run["text"]
    assert '"kind": "chirp"' in run["text"]


def test_truncated_recording_is_reported_up_to_where_it_ends(run, tmp_path):
    source = run["dir"] / "bag" / "bag.mcap"
    cut = tmp_path / "cut.mcap"
    data = source.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    report = make_report(cut, tmp_path / "out")
    text = report.markdown_path.read_text()
    assert not report.complete and report.problem
    assert 0 < report.messages < sum(run["counts"].values())
    assert f"recovered {report.messages} messages up to t = {report.last_time_s:.4f} s" in text
    assert "x_traces" in report.figures


def _bag(folder: pathlib.Path, topics: dict) -> pathlib.Path:
    writer = BagWriter(folder)
    for topic, message in topics.items():
        writer.add_topic(topic, TYPES[topic])
        writer.write(topic, serialization.serialize_message(message), 0)
    writer.close()
    return folder


@pytest.mark.parametrize("case, expected", [
    ("missing", "no such file or folder"),
    ("text", "not an MCAP file"),
    ("empty_file", "not an MCAP file (empty file)"),
    ("no_mcap", "no .mcap file in the folder, nor a bag/ folder holding one"),
    ("empty_bag", "/bag: no .mcap file in the folder"),
    ("no_messages", "no messages"),
    ("clock_only", "no sensor blocks"),
])
def test_bad_input_is_a_one_line_error(tmp_path, capsys, case, expected):
    paths = {"missing": lambda: tmp_path / "nope",
             "text": lambda: _text(tmp_path / "notes.mcap", "hello"),
             "empty_file": lambda: _text(tmp_path / "empty.mcap", ""),
             "no_mcap": lambda: _folder(tmp_path / "folder"),
             "empty_bag": lambda: _folder(_folder(tmp_path / "run") / "bag").parent,
             "no_messages": lambda: _bag(tmp_path / "silent", {}),
             "clock_only": lambda: _bag(tmp_path / "clock", {"/clock": Clock()})}
    args = build_parser().parse_args(["report", str(paths[case]())])
    assert args.func(args) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: report: ") and expected in err and err.count("\n") == 1


def _text(path: pathlib.Path, content: str) -> pathlib.Path:
    path.write_text(content)
    return path


def _folder(path: pathlib.Path) -> pathlib.Path:
    path.mkdir()
    return path


def test_cli_reports_a_recording_folder_into_out(run, tmp_path, capsys):
    """A recording folder of its own (no run folder, no params): 20 blocks, no chirp."""
    r, u, y = run["signals"]
    bag_dir = tmp_path / "recording"
    _write_recording(bag_dir, r, u, y, blocks=20)
    args = build_parser().parse_args(["report", str(bag_dir), "--out", str(tmp_path / "out")])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "report: reading" in out and str(tmp_path / "out" / "report.md") in out
    text = (tmp_path / "out" / "report.md").read_text()
    assert "scenario: not identified" in text and "## Node parameters" not in text
    assert "20 blocks of 30 samples" in text


@pytest.fixture(scope="module")
def short_run(run, tmp_path_factory):
    """A run folder of 20 blocks (no chirp) with the node parameters of ``run``."""
    run_dir = tmp_path_factory.mktemp("forms") / "short"
    r, u, y = run["signals"]
    _write_recording(run_dir / "bag", r, u, y, blocks=20)
    (run_dir / "params").symlink_to(run["dir"] / "params")
    return run_dir


@pytest.mark.parametrize("form", ["run folder", "recording folder", "mcap file"])
def test_cli_takes_the_run_folder_the_recording_folder_or_the_file(short_run, tmp_path,
                                                                   capsys, form):
    """Each form names the same recording, and the same run folder (its parameters)."""
    path = {"run folder": short_run, "recording folder": short_run / "bag",
            "mcap file": short_run / "bag" / "bag.mcap"}[form]
    args = build_parser().parse_args(["report", str(path), "--out", str(tmp_path)])
    assert args.func(args) == 0
    assert f"report: reading {short_run / 'bag' / 'bag.mcap'}" in capsys.readouterr().out
    text = (tmp_path / "report.md").read_text()
    assert "# Run report: short" in text and "20 blocks of 30 samples" in text
    assert "`x.rig.yaml`:" in text


def _figure(kind: str):
    """One figure drawn from small made-up data."""
    t = np.arange(3000) * TS_S
    events = plots.PlotEvents(payload_s=[0.05], mode_s=[0.06], tuning_s=[0.02, 0.07],
                              chirp_spans_s=[(0.01, 0.08)])
    wave = np.sin(2 * np.pi * 50 * t)
    f_hz = np.linspace(100, 3000, 300)
    g = PLANT.frequency_response(f_hz)
    draw = {
        "traces": lambda: plots.plot_traces(t, wave, wave, wave, events, "traces"),
        "estimates": lambda: plots.plot_estimates(
            t[::30], np.full(100, 0.1), np.arange(100) % 10 == 0,
            {"f1_hz": np.full(10, 716.0), "zeta": np.full(10, 0.01),
             "sigma_rad_s": np.full(10, 3200.0)}, [0.0, 0.05],
            {"f1_hz": [716.0, 505.0], "zeta": [0.011, 0.008], "sigma_rad_s": [3200.0, 2256.0]},
            events, 0.1, "estimates"),
        "gains": lambda: plots.plot_gains(
            [0.02, 0.07], {"k_d": [1.0, 2.0], "d": [-0.7, -0.72]}, [0.04],
            {"k_d": [3.0], "d": [-0.6]}, {"k_d": 0.5}, events, 0.1, "gains"),
        "tracking": lambda: plots.plot_tracking_error(t, wave * 1e-3, t[::30],
                                                      np.full(100, 1e-3), events, "tracking"),
        "frf": lambda: plots.plot_frf(f_hz, g * 1.01, np.ones_like(f_hz), g, "model", "frf"),
    }
    return draw[kind]()


@pytest.mark.parametrize("kind", ["traces", "estimates", "gains", "tracking", "frf"])
def test_figures_have_units_on_every_axis_and_legends_off_the_data(kind):
    fig = _figure(kind)
    fig.canvas.draw()
    axes = fig.get_axes()
    assert all("(" in ax.get_ylabel() and ")" in ax.get_ylabel() for ax in axes)
    assert "(s)" in axes[-1].get_xlabel() or "(Hz)" in axes[-1].get_xlabel()
    assert fig.legends, "the legend is in the figure margin"
    renderer = fig.canvas.get_renderer()
    for legend in fig.legends:
        box = legend.get_window_extent(renderer)
        assert not any(box.overlaps(ax.get_window_extent(renderer)) for ax in axes)
    assert all(ax.get_legend() is None for ax in axes)
