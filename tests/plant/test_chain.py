"""The discretised chain of one or several axes: one axis alone is the SISO chain, and a
coupled stage's frequency response is the model's at the coupled modes."""
import numpy as np
import pytest

from nanopos_plant.chain import Coupling, discretise_chain, discretise_stage
from nanopos_plant.daq import DaqChain
from nanopos_plant.presets import load_plant

SAMPLE_TIME_S = 1 / 30e3


def _discrete_frf(stage, to_axis: int, from_axis: int, frequency_hz: float) -> complex:
    z = np.exp(2j * np.pi * frequency_hz * SAMPLE_TIME_S)
    n = stage.a.shape[0]
    return complex(stage.c[to_axis] @ np.linalg.solve(z * np.eye(n) - stage.a,
                                                      stage.b_u[:, from_axis]))


def _filter(cutoff_hz: float, frequency_hz: float) -> complex:
    if cutoff_hz <= 0:
        return 1.0
    s, w = 2j * np.pi * frequency_hz, 2 * np.pi * cutoff_hz
    return w**2 / (s**2 + np.sqrt(2) * w * s + w**2)


def test_one_axis_of_a_stage_is_the_single_axis_chain():
    plant, daq = load_plant("seed000_x"), DaqChain(reconstruction_cutoff_hz=10e3,
                                                   anti_aliasing_cutoff_hz=10e3)
    alone = discretise_chain(plant, daq, SAMPLE_TIME_S)
    stage = discretise_stage([plant], [daq], SAMPLE_TIME_S).axis(0)
    for field in ("a", "b_u", "b_n", "c"):
        assert np.array_equal(getattr(alone, field), getattr(stage, field))


@pytest.mark.parametrize("gain_db", [-20.0, -40.0])
@pytest.mark.parametrize("filters_hz", [0.0, 10e3])
def test_the_coupled_frf_matches_the_model_at_the_coupled_modes(gain_db, filters_hz):
    x, y = load_plant("seed000_x"), load_plant("seed000_y")
    daq_x = DaqChain(amplifier_gain=2.0, sensor_gain_v_per_unit=1.5,
                     reconstruction_cutoff_hz=filters_hz, anti_aliasing_cutoff_hz=filters_hz)
    daq_y = DaqChain(amplifier_gain=3.0, sensor_gain_v_per_unit=0.5,
                     reconstruction_cutoff_hz=filters_hz, anti_aliasing_cutoff_hz=filters_hz)
    couplings = [Coupling(0, 1, gain_db, (1, 2)), Coupling(1, 0, gain_db - 6.0, (1,))]
    stage = discretise_stage([x, y], [daq_x, daq_y], SAMPLE_TIME_S, couplings)
    for coupling, source, target, daq_s, daq_t in ((couplings[0], x, y, daq_x, daq_y),
                                                   (couplings[1], y, x, daq_y, daq_x)):
        for mode in coupling.modes:
            f = source.modes[mode - 1].omega_n_rad_s / (2 * np.pi)
            s = 2j * np.pi * f
            modes = sum(source.modes[m - 1].sigma**2 / (s**2 + 2 * source.modes[m - 1].zeta
                                                        * source.modes[m - 1].omega_n_rad_s * s
                                                        + source.modes[m - 1].omega_n_rad_s**2)
                        for m in coupling.modes)
            model = (coupling.gain * daq_s.amplifier_gain * daq_t.sensor_gain_v_per_unit * modes
                     * _filter(filters_hz, f) ** 2 * np.exp(-s * SAMPLE_TIME_S / 2))
            measured = _discrete_frf(stage, coupling.to_axis, coupling.from_axis, f)
            assert 20 * np.log10(abs(measured) / abs(model)) == pytest.approx(0.0, abs=1.0)


def test_the_direct_paths_are_unchanged_by_the_coupling():
    x, y, daq = load_plant("seed000_x"), load_plant("seed000_y"), DaqChain()
    alone = discretise_stage([x, y], [daq, daq], SAMPLE_TIME_S)
    coupled = discretise_stage([x, y], [daq, daq], SAMPLE_TIME_S, [Coupling(0, 1, -30.0)])
    f = x.modes[0].omega_n_rad_s / (2 * np.pi)
    assert _discrete_frf(alone, 0, 0, f) == pytest.approx(_discrete_frf(coupled, 0, 0, f))
    assert _discrete_frf(alone, 1, 0, f) == 0.0


@pytest.mark.parametrize("coupling, message", [
    (Coupling(0, 0, -20.0), "two different axes"), (Coupling(0, 2, -20.0), "two different axes"),
    (Coupling(0, 1, -20.0, (9,)), "mode 9 out of range")])
def test_bad_couplings_are_refused(coupling, message):
    x, daq = load_plant("seed000_x"), DaqChain()
    with pytest.raises(ValueError, match=message):
        discretise_stage([x, x], [daq, daq], SAMPLE_TIME_S, [coupling])


def test_the_true_position_is_what_the_sensor_sees_before_its_gain():
    x, y = load_plant("seed000_x"), load_plant("seed000_y")
    daqs = [DaqChain(sensor_gain_v_per_unit=2.0), DaqChain(sensor_gain_v_per_unit=0.5)]
    stage = discretise_stage([x, y], daqs, SAMPLE_TIME_S, [Coupling(0, 1, -25.0, (1, 3))])
    assert np.allclose(stage.c, np.diag([2.0, 0.5]) @ stage.position)
    assert np.count_nonzero(stage.position[1, :2 * x.n_modes]) == 2    # modes 1 and 3 of x
