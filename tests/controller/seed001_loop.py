"""What the seed 001 law tests (``test_notch.py``, ``test_ppf.py``) share: the 10 kHz stage of
eq. 1, its resonance before and after the change, and the loop experiments run on it."""
import dataclasses
import math

import numpy as np
import pytest

from nanopos_controller import kernels
from nanopos_plant.daq import DaqChain
from nanopos_plant.modal import ModalPlant
from nanopos_plant.reference import Sine, Triangle
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 1e-4  # seed 001, Sec. 5
W56, W40 = 2 * math.pi * 56.0, 2 * math.pi * 40.0


def stage(omega_rad_s, gain=1.0):
    """Seed 001, eq. 1 (zeta 0.01), with static gain ``gain``."""
    return ModalPlant.from_arrays([omega_rad_s], [0.01], [math.sqrt(gain) * omega_rad_s])


def check_kernel_is_its_linear_model(scheme, params, linear_model, state_size, seed):
    """The kernel of ``scheme`` steps exactly as its discrete linear model on random inputs."""
    a, b, c, d = linear_model(params, SAMPLE_TIME_S)
    rng = np.random.default_rng(seed)
    state = np.zeros(state_size)
    x = np.zeros(state_size)
    for r, y in rng.standard_normal((2000, 2)):
        u = kernels.control_step(kernels.LAWS[scheme].law_id, params, state, r, y)
        assert u == pytest.approx(c @ x + d @ [r, y], rel=1e-9, abs=1e-9)
        x = a @ x + b @ [r, y]
        np.testing.assert_allclose(state, x, rtol=1e-9, atol=1e-9)


def steady_amplitude(scheme, params, frequency_hz):
    """Half the peak-to-peak ``y`` of the closed loop around the 56 Hz stage, settled, for a
    0.1 V sine reference."""
    loop = SampleLoop(stage(W56), DaqChain(), SAMPLE_TIME_S, Sine(0.1, frequency_hz),
                      scheme=scheme, tuning=params)
    sensor = loop.run_block(40000).sensor_v  # 4 s: the lightly damped mode settles
    return 0.5 * np.ptp(sensor[-10000:])


def swap_jump(scheme, old, new, law=None, monkeypatch=None):
    """|du| at a mid-run swap on a 5 Hz triangle and the typical per-sample change before it;
    ``law`` replaces the scheme's law for the run (through ``monkeypatch``)."""
    if law is not None:
        monkeypatch.setitem(kernels.LAWS, scheme, law)
    loop = SampleLoop(stage(W56), DaqChain(), SAMPLE_TIME_S, Triangle(1.0, 5.0), scheme=scheme,
                      tuning=old)
    before = np.concatenate([loop.run_block(100).actuator_v for _ in range(53)])
    loop.request_tuning(scheme, new)
    after = loop.run_block(100).actuator_v
    return abs(after[0] - before[-1]), np.median(np.abs(np.diff(before[-300:])))


def naive_law(scheme):
    """The scheme's law with its bumpless hand-over switched off (the state kept as it was)."""
    return dataclasses.replace(kernels.LAWS[scheme], bumpless=lambda old, new, state: state)
