"""The rig's sample loop measured as a lab would: swept-sine FRF against the model, step
response, quantisation, saturation, payload events, block-size independence, modes."""
import math

import numpy as np
import pytest

from nanopos_common.modes import CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.payload import make_event, resolve_events
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Constant, Sine, Step, make_reference
from nanopos_rig.sample_loop import SampleLoop

FS_HZ = 30000.0
TS_S = 1.0 / FS_HZ
IDEAL = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0))


def _run(loop, n, block=3000):
    blocks = [loop.run_block(min(block, n - i)) for i in range(0, n, block)]
    return (np.concatenate([b.reference for b in blocks]),
            np.concatenate([b.actuator_v for b in blocks]),
            np.concatenate([b.sensor_v for b in blocks]))


def _sine_response(plant, f_hz, daq=IDEAL):
    """Complex gain y/u at f_hz from the steady state of a sine (least-squares fit)."""
    loop = SampleLoop(plant, daq, TS_S, Sine(0.05, f_hz))
    # settle: the first mode decays with time constant 1 / (zeta omega) ~ 20 ms
    n_settle, n_fit = int(0.25 * FS_HZ), int(0.1 * FS_HZ)
    _run(loop, n_settle)
    r, u, y = _run(loop, n_fit)
    t = (n_settle + np.arange(n_fit)) * TS_S
    basis = np.column_stack([np.sin(2 * np.pi * f_hz * t), np.cos(2 * np.pi * f_hz * t)])
    a_u, _, _, _ = np.linalg.lstsq(basis, u, rcond=None)
    a_y, _, _, _ = np.linalg.lstsq(basis, y, rcond=None)
    return complex(a_y[0], a_y[1]) / complex(a_u[0], a_u[1])


@pytest.mark.parametrize("f_hz", [300.0, 600.0, 690.0, 716.2, 740.0, 850.0, 1000.0])
def test_swept_sine_frf_matches_the_model(f_hz):
    """Magnitude within 1 %, phase within 1 deg of G(j w) e^{-j w T/2} (the zero-order hold's
    half-sample delay), around the first resonance and between modes 1 and 2."""
    plant = load_plant("seed000_x")
    measured = _sine_response(plant, f_hz)
    omega = 2 * np.pi * f_hz
    expected = plant.frequency_response(f_hz) * np.exp(-1j * omega * TS_S / 2)
    assert abs(measured) == pytest.approx(abs(expected), rel=0.01)
    assert math.degrees(abs(np.angle(measured / expected))) < 1.0


def test_frf_with_butterworth_filters_includes_their_lag():
    plant = load_plant("seed003_stage")
    daq = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0), reconstruction_cutoff_hz=850.0,
                   anti_aliasing_cutoff_hz=850.0)
    f_hz = 500.0
    s = 2j * np.pi * f_hz
    w_c = 2 * np.pi * 850.0
    butter = w_c**2 / (s**2 + math.sqrt(2) * w_c * s + w_c**2)
    expected = plant.frequency_response(f_hz) * butter**2 * np.exp(-s * TS_S / 2)
    measured = _sine_response(plant, f_hz, daq)
    assert abs(measured) == pytest.approx(abs(expected), rel=0.01)
    assert math.degrees(abs(np.angle(measured / expected))) < 1.0


def test_step_response_settles_at_the_static_gain_and_rings_at_mode_1():
    plant = load_plant("seed000_x")
    loop = SampleLoop(plant, IDEAL, TS_S, Step(0.2))
    _, _, y = _run(loop, int(0.3 * FS_HZ))
    assert y[-3000:].mean() == pytest.approx(0.2 * plant.static_gain, rel=1e-3)
    ring = y[: int(0.05 * FS_HZ)] - 0.2 * plant.static_gain
    spectrum = np.abs(np.fft.rfft(ring * np.hanning(ring.size), 16 * ring.size))
    peak_hz = np.fft.rfftfreq(16 * ring.size, TS_S)[np.argmax(spectrum)]
    assert peak_hz == pytest.approx(716.2, rel=0.01)
    assert y.max() > 1.5 * 0.2 * plant.static_gain   # lightly damped: large overshoot


def test_quantisation_is_visible_on_both_converters():
    daq = DaqChain(dac=Converter(bits=8, min_v=-1, max_v=1), adc=Converter(bits=8, min_v=-1,
                                                                          max_v=1))
    loop = SampleLoop(load_plant("seed000_x"), daq, TS_S, Sine(0.3, 50.0))
    _, u, y = _run(loop, 3000)
    step_v = 2.0 / 256
    np.testing.assert_allclose(np.round(u / step_v) * step_v, u, atol=1e-12)
    np.testing.assert_allclose(np.round(y / step_v) * step_v, y, atol=1e-12)
    assert len(np.unique(y)) < 60


def test_dac_range_and_amplifier_limit_saturate():
    daq = DaqChain(dac=Converter(bits=0, min_v=-1.0, max_v=1.0), adc=Converter(bits=0))
    loop = SampleLoop(load_plant("seed000_x"), daq, TS_S, Constant(3.0))
    _, u, y = _run(loop, 6000)
    assert u.max() == 1.0
    amp = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0), amplifier_gain=20.0,
                   amplifier_limit_v=10.0)
    loop = SampleLoop(load_plant("seed000_x"), amp, TS_S, Constant(3.0))
    _, u, _ = _run(loop, 100)
    assert u.max() == pytest.approx(0.5)   # 10 V out of a gain of 20


def test_adc_range_clips_the_reading():
    daq = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0, min_v=-0.05, max_v=0.05))
    loop = SampleLoop(load_plant("seed000_x"), daq, TS_S, Step(0.2))
    _, _, y = _run(loop, 3000)
    assert y.max() == 0.05


def test_payload_event_moves_the_resonance_as_computed():
    plant = load_plant("seed000_x")
    events = resolve_events([make_event({"time_s": 0.1, "first_mode_frequency_hz": 505.0})],
                            plant)
    ref = make_reference([{"kind": "step", "amplitude_v": 0.2},
                          {"kind": "step", "amplitude_v": 0.2, "start_s": 0.1}])
    loop = SampleLoop(plant, IDEAL, TS_S, ref, events=events)
    blocks = [loop.run_block(30) for _ in range(int(0.2 * FS_HZ) // 30)]
    (change,) = [c for b in blocks for c in b.plant_changes]
    assert change.first_sample == 3000
    assert change.plant.modes[0].omega_n_rad_s / (2 * math.pi) == pytest.approx(505.0)
    y = np.concatenate([b.sensor_v for b in blocks])
    ring = y[3000:4500] - y[-1]
    spectrum = np.abs(np.fft.rfft(ring * np.hanning(ring.size), 16 * ring.size))
    assert np.fft.rfftfreq(16 * ring.size, TS_S)[np.argmax(spectrum)] == pytest.approx(
        505.0, rel=0.015)


def test_block_size_does_not_change_the_run():
    """Same seed, same samples, noise included, whether blocks are 1, 30 or 300 samples."""
    daq = DaqChain(sensor_noise_std_v=1e-3)
    plant = load_plant("seed000_x")
    events = resolve_events([make_event({"time_s": 0.005, "added_mass_ratio": 0.5})], plant)
    runs = []
    for block in (1, 30, 300):
        loop = SampleLoop(plant, daq, TS_S, Step(0.2), events=events, seed=3)
        runs.append(_run(loop, 600, block))
    for other in runs[1:]:
        for a, b in zip(runs[0], other):
            np.testing.assert_array_equal(a, b)


def test_identification_mode_adds_noise_and_sets_the_law_aside():
    loop = SampleLoop(load_plant("seed000_x"), IDEAL, TS_S, Constant(0.1), seed=1)
    loop.request_tuning("open_loop", [0.5])
    first = loop.run_block(300)
    np.testing.assert_allclose(first.actuator_v, 0.05)
    loop.request_mode(OPEN_LOOP_IDENTIFICATION, identification_std_v=0.2)
    ident = loop.run_block(3000)
    assert ident.mode == OPEN_LOOP_IDENTIFICATION
    assert np.std(ident.actuator_v - 0.1) == pytest.approx(0.2, rel=0.1)
    loop.request_mode(CLOSED_LOOP)
    back = loop.run_block(300)
    np.testing.assert_allclose(back.actuator_v, 0.05)


def test_the_next_mode_is_the_one_requested_last():
    """The rig compares each supervisor answer with the mode of the next block: open then
    closed within one block leaves the loop closed."""
    loop = SampleLoop(load_plant("seed000_x"), IDEAL, TS_S, Constant(0.1), seed=1)
    loop.request_tuning("open_loop", [0.5])
    axis = loop.axes[0]
    assert axis.next_mode == CLOSED_LOOP
    loop.request_mode(OPEN_LOOP_IDENTIFICATION, identification_std_v=0.2)
    assert (axis.mode, axis.next_mode) == (CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION)
    loop.request_mode(CLOSED_LOOP)
    assert axis.next_mode == CLOSED_LOOP
    block = loop.run_block(300)
    assert block.mode == CLOSED_LOOP
    np.testing.assert_allclose(block.actuator_v, 0.05)


def test_bad_tuning_is_refused():
    loop = SampleLoop(load_plant("seed000_x"), IDEAL, TS_S, Constant(0.1))
    with pytest.raises(ValueError, match="open_loop"):
        loop.request_tuning("open_loop", [float("nan")])
    with pytest.raises(ValueError, match="scheme"):
        loop.request_tuning("no_such_law", [1.0])


def test_filter_above_nyquist_is_refused():
    with pytest.raises(ValueError, match="anti_aliasing_cutoff_hz"):
        SampleLoop(load_plant("seed000_x"), DaqChain(anti_aliasing_cutoff_hz=20e3), TS_S,
                   Constant(0.0))


def test_warm_up_compiles_every_signature_the_blocks_use():
    """After ``warm_up`` no block compiles: neither the usual strided window of the look-ahead
    nor the contiguous one of a block as long as the whole look-ahead."""
    from nanopos_rig import sample_loop

    loop = SampleLoop(load_plant("seed000_x"), DaqChain(sensor_noise_std_v=1e-3), TS_S,
                      Step(0.2), seed=1)
    loop.warm_up()
    compiled = len(sample_loop._run_segment.signatures)
    for size in (30, 300, 1, sample_loop._LOOKAHEAD_SAMPLES + 7):
        loop.run_block(size)
    assert len(sample_loop._run_segment.signatures) == compiled


def test_the_notch_law_resumes_bumplessly_after_identification():
    """POEDM's switch back (seed 001, Algorithm 1): the PI + notch law comes back at the
    reference it left open loop at, not with the history it had when identification began."""
    from nanopos_controller.retune import RigContext, tuning_rule
    from nanopos_plant.reference import Triangle

    plant = load_plant("seed001_stage")
    mode = plant.modes[0]
    tuning = tuning_rule("anf")(mode.omega_n_rad_s, mode.zeta, mode.sigma,
                                RigContext(sample_time_s=1e-4, dac_min_v=-20.0, dac_max_v=20.0))
    loop = SampleLoop(plant, IDEAL, 1e-4, Triangle(1.0, 1.0), seed=2, scheme="anf",
                      tuning=tuning)
    loop.run_block(2000)
    loop.request_mode(OPEN_LOOP_IDENTIFICATION, identification_std_v=0.0)
    ident = loop.run_block(3000)      # 0.3 s open loop: the reference moves 1.2 V meanwhile
    loop.request_mode(CLOSED_LOOP)
    back = loop.run_block(10)
    assert abs(back.actuator_v[0] - ident.actuator_v[-1]) < 0.01
