"""The data-acquisition chain around the stage: DAC, reconstruction filter, amplifier, sensor,
noise, anti-aliasing filter, ADC.

Signal path (seed 003, Fig. 1)::

    u_cmd -> DAC (clip to range, quantise) -> amplifier input limit -> W_rc -> K_a -> stage G
          -> sensor gain -> + noise -> W_aa -> ADC (clip to range, quantise) -> y

The filters are the 2nd-order Butterworth low-passes of seed 003, Table 2
(``zeta = 1/sqrt(2)``, ``omega_0 = beta_0**0.5 = 2 pi f_c``). Reading settled here: the
amplifier's voltage limit is applied to its input (the held DAC voltage, times the gain)
rather than to its output after the reconstruction filter, so that the linear chain from the
DAC to the ADC can be discretised exactly; the only difference is the reconstruction filter's
4 % step overshoot, which is not clipped.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from nanopos_common.checks import finite

__all__ = ["Converter", "DaqChain", "butterworth2_state_space"]


@dataclasses.dataclass(frozen=True)
class Converter:
    """A DAC or ADC: clips to ``[min_v, max_v]`` and rounds to ``2**bits`` levels over the range.

    ``bits = 0`` means an ideal converter (clipping only). Levels are mid-tread:
    ``q = (max_v - min_v) / 2**bits`` and a value maps to ``round(v / q) * q``.
    """

    bits: int = 16
    min_v: float = -10.0
    max_v: float = 10.0

    def __post_init__(self):
        if (isinstance(self.bits, bool) or not isinstance(self.bits, int)
                or not 0 <= self.bits <= 32):
            raise ValueError(f"bits must be an integer in 0..32, got {self.bits!r}")
        lo, hi = finite("min_v", self.min_v), finite("max_v", self.max_v)
        if not lo < hi:
            raise ValueError(f"range must have min_v < max_v, got [{lo}, {hi}]")

    @property
    def step_v(self) -> float:
        """Quantisation step, 0 for an ideal converter."""
        return 0.0 if self.bits == 0 else (self.max_v - self.min_v) / 2.0**self.bits

    def convert(self, value_v):
        """Vectorised clip and quantise (the compiled loop does the same per sample)."""
        v = np.clip(np.asarray(value_v, float), self.min_v, self.max_v)
        q = self.step_v
        return v if q == 0.0 else np.round(v / q) * q


def butterworth2_state_space(cutoff_hz: float):
    """Continuous ``(A, B, C)`` of ``omega_c**2 / (s**2 + sqrt(2) omega_c s + omega_c**2)``."""
    w = 2.0 * math.pi * cutoff_hz
    a = np.array([[0.0, 1.0], [-w * w, -math.sqrt(2.0) * w]])
    b = np.array([[0.0], [w * w]])
    c = np.array([[1.0, 0.0]])
    return a, b, c


@dataclasses.dataclass(frozen=True)
class DaqChain:
    """Converters, amplifier, sensor and filters of one axis.

    ``amplifier_gain`` multiplies the (filtered) DAC voltage; the stage model maps amplifier
    output to displacement in the unit the sensor gain converts to volts. For the seed 000
    presets the stage model already runs from amplifier input to sensor volts, so both gains
    are 1. ``reconstruction_cutoff_hz`` / ``anti_aliasing_cutoff_hz`` of 0 leave the filter out.
    """

    dac: Converter = Converter()
    adc: Converter = Converter()
    amplifier_gain: float = 1.0
    amplifier_limit_v: float = math.inf
    sensor_gain_v_per_unit: float = 1.0
    sensor_noise_std_v: float = 0.0
    reconstruction_cutoff_hz: float = 0.0
    anti_aliasing_cutoff_hz: float = 0.0

    def __post_init__(self):
        gain = finite("amplifier_gain", self.amplifier_gain)
        if gain <= 0.0:
            raise ValueError(f"amplifier_gain must be > 0, got {gain}")
        if not self.amplifier_limit_v > 0.0:
            raise ValueError(f"amplifier_limit_v must be > 0, got {self.amplifier_limit_v!r}")
        if finite("sensor_gain_v_per_unit", self.sensor_gain_v_per_unit) <= 0.0:
            raise ValueError(
                f"sensor_gain_v_per_unit must be > 0, got {self.sensor_gain_v_per_unit}")
        if finite("sensor_noise_std_v", self.sensor_noise_std_v) < 0.0:
            raise ValueError(f"sensor_noise_std_v must be >= 0, got {self.sensor_noise_std_v}")
        for name in ("reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz"):
            if finite(name, getattr(self, name)) < 0.0:
                raise ValueError(f"{name} must be >= 0 (0 = no filter), got {getattr(self, name)}")

    @property
    def dac_input_limit_v(self) -> float:
        """The DAC voltage at which the amplifier output reaches its limit."""
        return self.amplifier_limit_v / self.amplifier_gain

    def check_sample_time(self, sample_time_s: float) -> None:
        """Filters must sit below the Nyquist frequency (seed 003, Sec. 2.2)."""
        nyquist_hz = 0.5 / sample_time_s
        for name in ("reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz"):
            if getattr(self, name) > nyquist_hz:
                raise ValueError(f"{name} {getattr(self, name)} Hz is above the Nyquist "
                                 f"frequency {nyquist_hz:g} Hz of the sample rate")
