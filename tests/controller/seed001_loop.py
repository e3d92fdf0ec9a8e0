"""What the seed 001 law tests (``test_notch.py``, ``test_ppf.py``) share: the 10 kHz stage of
eq. 1, its resonance before and after the change, and the loop experiments run on it."""
import math

import numpy as np

from nanopos_plant.daq import DaqChain
from nanopos_plant.modal import ModalPlant
from nanopos_plant.reference import Sine, Triangle
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 1e-4  # seed 001, Sec. 5
W56, W40 = 2 * math.pi * 56.0, 2 * math.pi * 40.0


def stage(omega_rad_s, gain=1.0):
    """Seed 001, eq. 1 (zeta 0.01), with static gain ``gain``."""
    return ModalPlant.from_arrays([omega_rad_s], [0.01], [math.sqrt(gain) * omega_rad_s])


def steady_amplitude(scheme, params, frequency_hz):
    """Half the peak-to-peak ``y`` of the closed loop around the 56 Hz stage, settled, for a
    0.1 V sine reference."""
    loop = SampleLoop(stage(W56), DaqChain(), SAMPLE_TIME_S, Sine(0.1, frequency_hz),
                      scheme=scheme, tuning=params)
    sensor = loop.run_block(40000).sensor_v  # 4 s: the lightly damped mode settles
    return 0.5 * np.ptp(sensor[-10000:])


def swap_jump(scheme, old, new):
    """|du| at a mid-run swap on a 5 Hz triangle and the typical per-sample change before it."""
    loop = SampleLoop(stage(W56), DaqChain(), SAMPLE_TIME_S, Triangle(1.0, 5.0), scheme=scheme,
                      tuning=old)
    before = np.concatenate([loop.run_block(100).actuator_v for _ in range(53)])
    loop.request_tuning(scheme, new)
    after = loop.run_block(100).actuator_v
    return abs(after[0] - before[-1]), np.median(np.abs(np.diff(before[-300:])))

