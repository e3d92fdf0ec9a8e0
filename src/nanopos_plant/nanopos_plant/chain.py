"""The stage's linear chain from DAC output to ADC input, discretised for the sample loop.

Reconstruction filter, amplifier gain, modal stage, sensor gain and anti-aliasing filter in
series, with the sensor noise entering before the anti-aliasing filter. The chain is
discretised exactly for the zero-order-held DAC voltage and a zero-order-held noise sample
(the matrix exponential of the augmented system)::

    x_{k+1} = A_d x_k + B_u u_k + B_n n_k,    y_k = C x_k + D_n n_k
"""
from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

from .daq import DaqChain, butterworth2_state_space
from .modal import ModalPlant

__all__ = ["DiscreteChain", "discretise_chain"]


@dataclasses.dataclass(frozen=True)
class DiscreteChain:
    """``x+ = a x + b_u u + b_n n``, ``y = c x + d_n n`` at one sample time."""

    a: np.ndarray
    b_u: np.ndarray
    b_n: np.ndarray
    c: np.ndarray
    d_n: float

    def packed(self) -> np.ndarray:
        """``[[a, b_u, b_n], [c, 0, d_n]]`` as one contiguous array for the compiled loop."""
        n = self.a.shape[0]
        out = np.zeros((n + 1, n + 2))
        out[:n, :n], out[:n, n], out[:n, n + 1] = self.a, self.b_u, self.b_n
        out[n, :n], out[n, n + 1] = self.c, self.d_n
        return out


def _continuous_chain(plant: ModalPlant, daq: DaqChain):
    """Continuous ``(A, B, C, D)`` with inputs ``[u_dac, noise]``; state ``[W_rc, G, W_aa]``."""
    a_g, b_g, c_g = plant.state_space()
    n_rc = 2 if daq.reconstruction_cutoff_hz > 0 else 0
    n_aa = 2 if daq.anti_aliasing_cutoff_hz > 0 else 0
    n_g = a_g.shape[0]
    n = n_rc + n_g + n_aa
    a = np.zeros((n, n))
    b = np.zeros((n, 2))
    c = np.zeros((1, n))
    d = np.zeros((1, 2))
    g = slice(n_rc, n_rc + n_g)
    a[g, g] = a_g
    if n_rc:
        a_rc, b_rc, c_rc = butterworth2_state_space(daq.reconstruction_cutoff_hz)
        a[:2, :2] = a_rc
        b[:2, 0:1] = b_rc
        a[g, :2] = daq.amplifier_gain * b_g @ c_rc
    else:
        b[g, 0:1] = daq.amplifier_gain * b_g
    sensor = daq.sensor_gain_v_per_unit * c_g
    if n_aa:
        a_aa, b_aa, c_aa = butterworth2_state_space(daq.anti_aliasing_cutoff_hz)
        aa = slice(n - 2, n)
        a[aa, aa] = a_aa
        a[aa, g] = b_aa @ sensor
        b[aa, 1:2] = b_aa
        c[:, aa] = c_aa
    else:
        c[:, g] = sensor
        d[0, 1] = 1.0
    return a, b, c, d


def discretise_chain(plant: ModalPlant, daq: DaqChain, sample_time_s: float) -> DiscreteChain:
    """Exact zero-order-hold discretisation (matrix exponential of the augmented system)."""
    a, b, c, d = _continuous_chain(plant, daq)
    n, m = a.shape[0], b.shape[1]
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = a
    augmented[:n, n:] = b
    phi = scipy.linalg.expm(augmented * sample_time_s)
    a_d, b_d = phi[:n, :n], phi[:n, n:]
    return DiscreteChain(np.ascontiguousarray(a_d), np.ascontiguousarray(b_d[:, 0]),
                         np.ascontiguousarray(b_d[:, 1]), np.ascontiguousarray(c[0]),
                         float(d[0, 1]))
