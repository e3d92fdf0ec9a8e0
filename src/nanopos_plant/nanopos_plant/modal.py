"""Modal model of one flexure-stage axis (seed 000, eq. 1 and Table I).

Each mode i contributes ``sigma_i**2 / (s**2 + 2 zeta_i omega_i s + omega_i**2)``; the axis is
their sum, from the amplifier-input voltage to the sensor output. The continuous state of a mode
is its displacement contribution and that contribution's rate, so that a parameter change (a
payload event) keeps the physical state continuous.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from nanopos_common.checks import finite

__all__ = ["Mode", "ModalPlant", "payload_scaled"]


@dataclasses.dataclass(frozen=True)
class Mode:
    """One lightly damped mode: ``sigma**2 / (s**2 + 2 zeta omega_n s + omega_n**2)``."""

    omega_n_rad_s: float
    zeta: float
    sigma: float

    def __post_init__(self):
        for name in ("omega_n_rad_s", "zeta", "sigma"):
            finite(f"mode {name}", getattr(self, name))
        if self.omega_n_rad_s <= 0.0:
            raise ValueError(f"mode omega_n_rad_s must be > 0, got {self.omega_n_rad_s!r}")
        if not 0.0 < self.zeta < 1.0:
            raise ValueError(f"mode zeta must be in (0, 1), got {self.zeta!r}")
        if self.sigma <= 0.0:
            raise ValueError(f"mode sigma must be > 0, got {self.sigma!r}")

    @property
    def static_gain(self) -> float:
        """DC gain ``sigma**2 / omega_n**2``."""
        return self.sigma**2 / self.omega_n_rad_s**2


def payload_scaled(mode: Mode, mass_ratio: float) -> Mode:
    """The mode after a payload: mass ``m`` becomes ``m + dm`` with ``mass_ratio = m / (m + dm)``.

    Stiffness and damping coefficient stay, so ``omega_n**2`` and ``sigma**2`` scale by the
    ratio and ``zeta = c / (2 sqrt(k m))`` by its square root; the static gain stays.
    A ratio above 1 removes mass.
    """
    if not math.isfinite(mass_ratio) or mass_ratio <= 0.0:
        raise ValueError(f"mass_ratio must be > 0, got {mass_ratio!r}")
    root = math.sqrt(mass_ratio)
    return Mode(mode.omega_n_rad_s * root, min(mode.zeta * root, 0.999), mode.sigma * root)


@dataclasses.dataclass(frozen=True)
class ModalPlant:
    """A sum of modes, mode 1 (the dominant one) first."""

    modes: tuple[Mode, ...]

    def __post_init__(self):
        if not self.modes:
            raise ValueError("a modal plant needs at least one mode")
        object.__setattr__(self, "modes", tuple(self.modes))

    @classmethod
    def from_arrays(cls, omega_n_rad_s, zeta, sigma) -> "ModalPlant":
        omega_n_rad_s, zeta, sigma = (np.atleast_1d(np.asarray(a, float)) for a in
                                      (omega_n_rad_s, zeta, sigma))
        if not omega_n_rad_s.shape == zeta.shape == sigma.shape:
            raise ValueError("omega_n_rad_s, zeta and sigma need one entry per mode each")
        return cls(tuple(Mode(float(w), float(z), float(s))
                         for w, z, s in zip(omega_n_rad_s, zeta, sigma)))

    @property
    def n_modes(self) -> int:
        return len(self.modes)

    @property
    def static_gain(self) -> float:
        return sum(m.static_gain for m in self.modes)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(omega_n_rad_s, zeta, sigma)`` as arrays, one entry per mode."""
        return (np.array([m.omega_n_rad_s for m in self.modes]),
                np.array([m.zeta for m in self.modes]),
                np.array([m.sigma for m in self.modes]))

    def frequency_response(self, frequency_hz) -> np.ndarray:
        """Complex response ``G(j 2 pi f)``."""
        s = 2j * np.pi * np.asarray(frequency_hz, float)
        return sum(m.sigma**2 / (s**2 + 2 * m.zeta * m.omega_n_rad_s * s + m.omega_n_rad_s**2)
                   for m in self.modes)

    def state_space(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Continuous ``(A, B, C)``; state ``[p_1, v_1, p_2, v_2, ...]`` with ``y = sum p_i``."""
        n = 2 * self.n_modes
        a = np.zeros((n, n))
        b = np.zeros((n, 1))
        c = np.zeros((1, n))
        for i, m in enumerate(self.modes):
            a[2 * i, 2 * i + 1] = 1.0
            a[2 * i + 1, 2 * i] = -m.omega_n_rad_s**2
            a[2 * i + 1, 2 * i + 1] = -2.0 * m.zeta * m.omega_n_rad_s
            b[2 * i + 1, 0] = m.sigma**2
            c[0, 2 * i] = 1.0
        return a, b, c

    def with_mode(self, index: int, mode: Mode) -> "ModalPlant":
        """A copy with mode ``index`` (0-based) replaced."""
        if not 0 <= index < self.n_modes:
            raise ValueError(f"mode index {index + 1} out of range 1..{self.n_modes}")
        modes = list(self.modes)
        modes[index] = mode
        return ModalPlant(tuple(modes))
