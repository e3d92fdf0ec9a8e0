"""A stage of several axes in one sample loop, measured as a lab would: the coupled path's
swept-sine FRF against the model at the coupled modes, the direct paths as alone, block-size
independence with the front end and the scan on, and one axis exactly the single-axis loop."""
import math

import numpy as np
import pytest

from nanopos_plant.chain import Coupling
from nanopos_plant.creep import Creep
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.hysteresis import Hysteresis
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Constant, Sine, Staircase, Triangle
from nanopos_plant.topography import Grating
from nanopos_rig.sample_loop import AxisSetup, SampleLoop, StageLoop

FS_HZ = 30000.0
TS_S = 1.0 / FS_HZ
IDEAL = DaqChain(dac=Converter(bits=0), adc=Converter(bits=0))
X, Y = load_plant("seed000_x"), load_plant("seed000_y")


def _fit(signal: np.ndarray, f_hz: float) -> complex:
    t = np.arange(signal.size) * TS_S
    basis = np.column_stack([np.cos(2 * np.pi * f_hz * t), np.sin(2 * np.pi * f_hz * t)])
    a, b = np.linalg.lstsq(basis, signal, rcond=None)[0]
    return complex(a, -b)


def _drive_x(f_hz: float, couplings):
    """``y_y / u_x`` and ``y_x / u_x`` at ``f_hz`` from the steady state of a sine on x."""
    loop = StageLoop([AxisSetup(X, IDEAL, Sine(0.05, f_hz)), AxisSetup(Y, IDEAL, Constant(0.0))],
                     TS_S, couplings=couplings)
    # settle: mode 2 of x (zeta 0.0008) decays with time constant 1 / (zeta omega) ~ 0.15 s
    n_settle, n_fit = int(1.5 * FS_HZ), int(0.1 * FS_HZ)
    loop.run_stage_block(n_settle)
    block = loop.run_stage_block(n_fit)
    u = _fit(block.axes[0].actuator_v, f_hz)
    return _fit(block.axes[1].sensor_v, f_hz) / u, _fit(block.axes[0].sensor_v, f_hz) / u


@pytest.mark.parametrize("gain_db", [-20.0, -35.0])
def test_the_coupled_frf_matches_the_model_at_the_coupled_modes(gain_db):
    """The x actuator seen by the y sensor, at x's modes 1 and 2: the model's
    ``10**(dB/20) G_x`` restricted to the coupled modes, within 1 dB."""
    coupling = Coupling(0, 1, gain_db, (1, 2))
    for mode in (1, 2):
        f_hz = X.modes[mode - 1].omega_n_rad_s / (2 * np.pi)
        s = 2j * np.pi * f_hz
        model = coupling.gain * sum(
            m.sigma**2 / (s**2 + 2 * m.zeta * m.omega_n_rad_s * s + m.omega_n_rad_s**2)
            for m in X.modes[:2]) * np.exp(-s * TS_S / 2)
        coupled, _ = _drive_x(f_hz, [coupling])
        assert 20 * math.log10(abs(coupled) / abs(model)) == pytest.approx(0.0, abs=1.0)


def test_the_direct_path_of_a_coupled_stage_is_the_axis_alone():
    f_hz = 716.0
    _, direct = _drive_x(f_hz, [Coupling(0, 1, -30.0)])
    expected = X.frequency_response(f_hz) * np.exp(-1j * 2 * np.pi * f_hz * TS_S / 2)
    assert abs(direct) == pytest.approx(abs(expected), rel=0.01)
    assert math.degrees(abs(np.angle(direct / expected))) < 1.0


def _nonlinear_stage():
    daq = DaqChain(dac=Converter(16), adc=Converter(16), sensor_noise_std_v=1e-4,
                   reconstruction_cutoff_hz=10e3, anti_aliasing_cutoff_hz=10e3)
    front = dict(hysteresis=Hysteresis(0.12, 10.0), creep=Creep(0.02, 0.01, 3))
    axes = [AxisSetup(X, daq, Triangle(2.0, 50.0), scheme="open_loop", **front),
            AxisSetup(Y, daq, Staircase(0.5, 0.01, 8, -2.0), scheme="irc",
                      hysteresis_feedforward=True, **front)]
    return StageLoop(axes, TS_S, couplings=[Coupling(0, 1, -30.0), Coupling(1, 0, -25.0)],
                     seed=11, grating=Grating(pitch=0.5, step_height=1.0))


def test_block_size_does_not_change_a_stage_run():
    runs = []
    for block in (1, 30, 300):
        loop = _nonlinear_stage()
        blocks = [loop.run_stage_block(block) for _ in range(900 // block)]
        signals = [np.concatenate([b.height for b in blocks])]
        for i in range(2):
            for field in ("actuator_v", "sensor_v", "position"):
                signals.append(np.concatenate([getattr(b.axes[i], field) for b in blocks]))
        runs.append(np.stack(signals))
    assert np.array_equal(runs[0], runs[1]) and np.array_equal(runs[0], runs[2])
    assert set(np.unique(runs[0][0])) == {0.0, 1.0}    # the grating's heights, both seen


def test_one_axis_of_a_stage_is_the_single_axis_loop():
    daq = DaqChain(dac=Converter(16), adc=Converter(16), sensor_noise_std_v=1e-4)
    single = SampleLoop(X, daq, TS_S, Triangle(1.0, 100.0), seed=3, scheme="irc",
                        hysteresis=Hysteresis(0.1, 10.0), creep=Creep(0.03))
    stage = StageLoop([AxisSetup(X, daq, Triangle(1.0, 100.0), scheme="irc",
                                 hysteresis=Hysteresis(0.1, 10.0), creep=Creep(0.03))],
                      TS_S, seed=3)
    a = single.run_block(3000)
    b = stage.run_stage_block(3000).axes[0]
    assert np.array_equal(a.sensor_v, b.sensor_v) and np.array_equal(a.actuator_v, b.actuator_v)


def test_a_stage_is_refused_what_it_cannot_run():
    with pytest.raises(ValueError, match="two axes"):
        StageLoop([AxisSetup(X, IDEAL, Constant(0.0))], TS_S, grating=Grating())
    with pytest.raises(ValueError, match="hysteresis model"):
        AxisSetup(X, IDEAL, Constant(0.0), hysteresis_feedforward=True)
