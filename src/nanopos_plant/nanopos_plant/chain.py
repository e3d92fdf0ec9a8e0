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

__all__ = ["DiscreteChain", "DiscreteStage", "Coupling", "discretise_chain", "discretise_stage"]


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


@dataclasses.dataclass(frozen=True)
class Coupling:
    """Sensor ``to_axis`` sees the modes ``modes`` (numbers from 1) that actuator ``from_axis``
    drives, at ``gain_db`` of their direct response: ``G_to,from(s) = 10**(gain_db / 20)
    sum_{m in modes} sigma_m**2 / (s**2 + 2 zeta_m omega_m s + omega_m**2)``, with the modes of
    the ``from_axis`` stage (axes numbered from 0)."""

    from_axis: int
    to_axis: int
    gain_db: float
    modes: tuple[int, ...] = (1,)

    @property
    def gain(self) -> float:
        return 10.0 ** (self.gain_db / 20.0)


@dataclasses.dataclass(frozen=True)
class DiscreteStage:
    """``x+ = a x + b_u u + b_n n``, ``y = c x + d_n n`` for ``N`` axes (``u``, ``n``, ``y`` of
    length ``N``) at one sample time; ``position x`` is each axis's true displacement (before
    the sensor's gain, noise and filter), with the motion the couplings add."""

    a: np.ndarray
    b_u: np.ndarray
    b_n: np.ndarray
    c: np.ndarray
    d_n: np.ndarray
    position: np.ndarray

    def axis(self, index: int) -> DiscreteChain:
        """The chain as seen from axis ``index`` alone (its input and its sensor)."""
        return DiscreteChain(self.a, np.ascontiguousarray(self.b_u[:, index]),
                             np.ascontiguousarray(self.b_n[:, index]),
                             np.ascontiguousarray(self.c[index]), float(self.d_n[index]))


def _axis_blocks(plant: ModalPlant, daq: DaqChain):
    """One axis's continuous ``(A, B, C, D)``, inputs ``[u_dac, noise]``, state
    ``[W_rc, G, W_aa]``, and where its modes' states and its sensor's input sit."""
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
        sensed = (aa, b_aa)      # a sensor's input enters here, through B_aa
    else:
        c[:, g] = sensor
        d[0, 1] = 1.0
        sensed = None            # it is the output itself
    return a, b, c, d, g, sensed


def _continuous_stage(plants, daqs, couplings):
    blocks = [_axis_blocks(p, q) for p, q in zip(plants, daqs)]
    sizes = [blk[0].shape[0] for blk in blocks]
    offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    n, n_axes = int(offsets[-1]), len(blocks)
    a = np.zeros((n, n))
    b = np.zeros((n, 2 * n_axes))
    c = np.zeros((n_axes, n))
    d = np.zeros((n_axes, 2 * n_axes))
    position = np.zeros((n_axes, n))
    for i, (a_i, b_i, c_i, d_i, g, _) in enumerate(blocks):
        s = slice(offsets[i], offsets[i + 1])
        a[s, s] = a_i
        b[s, i], b[s, n_axes + i] = b_i[:, 0], b_i[:, 1]
        c[i, s] = c_i[0]
        d[i, n_axes + i] = d_i[0, 1]
        position[i, offsets[i] + g.start:offsets[i] + g.stop] = plants[i].state_space()[2][0]
    for coupling in couplings:
        source, target = coupling.from_axis, coupling.to_axis
        if not (0 <= source < n_axes and 0 <= target < n_axes and source != target):
            raise ValueError(f"coupling from axis {source} to axis {target}: needs two "
                             f"different axes of 0..{n_axes - 1}")
        plant = plants[source]
        picked = np.zeros(2 * plant.n_modes)
        for mode in coupling.modes:
            if not 1 <= mode <= plant.n_modes:
                raise ValueError(f"coupling from axis {source}: mode {mode} out of range "
                                 f"1..{plant.n_modes}")
            picked[2 * (mode - 1)] = 1.0
        g = blocks[source][4]
        columns = slice(offsets[source] + g.start, offsets[source] + g.stop)
        position[target, columns] += coupling.gain * picked
        row = coupling.gain * daqs[target].sensor_gain_v_per_unit * picked
        sensed = blocks[target][5]
        if sensed is None:
            c[target, columns] += row
        else:
            aa, b_aa = sensed
            rows = slice(offsets[target] + aa.start, offsets[target] + aa.stop)
            a[rows, columns] += b_aa @ row[None, :]
    return a, b, c, d, position


def discretise_stage(plants, daqs, sample_time_s: float, couplings=()) -> DiscreteStage:
    """Exact zero-order-hold discretisation of ``N`` axes (``plants[i]`` driven through
    ``daqs[i]``) with their cross-couplings: the matrix exponential of the augmented system."""
    if len(plants) != len(daqs) or not plants:
        raise ValueError("a stage needs one DAQ chain per axis, and at least one axis")
    a, b, c, d, position = _continuous_stage(list(plants), list(daqs), tuple(couplings))
    n, m = a.shape[0], b.shape[1]
    augmented = np.zeros((n + m, n + m))
    augmented[:n, :n] = a
    augmented[:n, n:] = b
    phi = scipy.linalg.expm(augmented * sample_time_s)
    n_axes = len(plants)
    a_d, b_d = phi[:n, :n], phi[:n, n:]
    return DiscreteStage(np.ascontiguousarray(a_d), np.ascontiguousarray(b_d[:, :n_axes]),
                         np.ascontiguousarray(b_d[:, n_axes:]), np.ascontiguousarray(c),
                         np.ascontiguousarray(d[:, n_axes:].diagonal()),
                         np.ascontiguousarray(position))


def discretise_chain(plant: ModalPlant, daq: DaqChain, sample_time_s: float) -> DiscreteChain:
    """Exact zero-order-hold discretisation of one axis (matrix exponential of the augmented
    system)."""
    return discretise_stage([plant], [daq], sample_time_s).axis(0)
