"""Reference trajectories, evaluated at sample times (vectorised over a block).

Kinds: ``step``, ``triangle``, ``staircase``, ``sine``, ``chirp`` (linear or logarithmic) and
``constant``; a list of specs is their sum. Gaussian identification noise is not a reference
kind: the sample loop adds it (seeded, per sample) where the scenario or the supervisor asks.
"""
from __future__ import annotations

import dataclasses
from typing import Mapping, Sequence

import numpy as np

from nanopos_common.checks import finite, positive, refuse_unknown_keys

__all__ = ["Reference", "Step", "Triangle", "Staircase", "Sine", "Chirp", "Constant", "Sum",
           "make_reference"]


class Reference:
    """A reference ``r(t)`` in sensor volts."""

    def evaluate(self, time_s: np.ndarray) -> np.ndarray:
        raise NotImplementedError


@dataclasses.dataclass(frozen=True)
class Constant(Reference):
    value_v: float = 0.0

    def __post_init__(self):
        finite("reference value_v", self.value_v)

    def evaluate(self, time_s):
        return np.full(np.shape(time_s), float(self.value_v))


@dataclasses.dataclass(frozen=True)
class Step(Reference):
    """``offset_v`` before ``start_s``, ``offset_v + amplitude_v`` from then on."""

    amplitude_v: float
    start_s: float = 0.0
    offset_v: float = 0.0

    def __post_init__(self):
        for name in ("amplitude_v", "start_s", "offset_v"):
            finite(f"reference {name}", getattr(self, name))

    def evaluate(self, time_s):
        t = np.asarray(time_s, float)
        return self.offset_v + np.where(t >= self.start_s, self.amplitude_v, 0.0)


@dataclasses.dataclass(frozen=True)
class Triangle(Reference):
    """Symmetric triangle between ``offset_v - amplitude_v`` and ``offset_v + amplitude_v``,
    starting at ``offset_v`` and rising (the phase of a sine)."""

    amplitude_v: float
    frequency_hz: float
    offset_v: float = 0.0

    def __post_init__(self):
        finite("reference amplitude_v", self.amplitude_v)
        positive("reference frequency_hz", self.frequency_hz)
        finite("reference offset_v", self.offset_v)

    def evaluate(self, time_s):
        phase = (np.asarray(time_s, float) * self.frequency_hz + 0.25) % 1.0
        return self.offset_v + self.amplitude_v * (1.0 - 4.0 * np.abs(phase - 0.5))


@dataclasses.dataclass(frozen=True)
class Staircase(Reference):
    """``n_steps`` steps of ``step_v`` each lasting ``step_duration_s``, then back down, repeating
    (the slow axis of a raster scan)."""

    step_v: float
    step_duration_s: float
    n_steps: int = 10
    offset_v: float = 0.0

    def __post_init__(self):
        finite("reference step_v", self.step_v)
        positive("reference step_duration_s", self.step_duration_s)
        if isinstance(self.n_steps, bool) or not isinstance(self.n_steps, int) or self.n_steps < 1:
            raise ValueError(f"reference n_steps must be an integer >= 1, got {self.n_steps!r}")
        finite("reference offset_v", self.offset_v)

    def evaluate(self, time_s):
        index = np.floor(np.asarray(time_s, float) / self.step_duration_s).astype(np.int64)
        return self.offset_v + self.step_v * (index % self.n_steps)


@dataclasses.dataclass(frozen=True)
class Sine(Reference):
    amplitude_v: float
    frequency_hz: float
    phase_rad: float = 0.0
    offset_v: float = 0.0

    def __post_init__(self):
        finite("reference amplitude_v", self.amplitude_v)
        positive("reference frequency_hz", self.frequency_hz)
        finite("reference phase_rad", self.phase_rad)
        finite("reference offset_v", self.offset_v)

    def evaluate(self, time_s):
        t = np.asarray(time_s, float)
        return self.offset_v + self.amplitude_v * np.sin(2 * np.pi * self.frequency_hz * t
                                                         + self.phase_rad)


@dataclasses.dataclass(frozen=True)
class Chirp(Reference):
    """Swept sine from ``start_hz`` to ``stop_hz`` over ``duration_s`` beginning at ``start_s``
    (zero outside the sweep), as the FRF measurement of seed 000, Sec. III."""

    amplitude_v: float
    start_hz: float
    stop_hz: float
    duration_s: float
    method: str = "linear"
    start_s: float = 0.0

    def __post_init__(self):
        finite("reference amplitude_v", self.amplitude_v)
        for name in ("start_hz", "stop_hz", "duration_s"):
            positive(f"reference {name}", getattr(self, name))
        finite("reference start_s", self.start_s)
        if self.method not in ("linear", "logarithmic"):
            raise ValueError(f"reference method must be linear or logarithmic, got {self.method!r}")

    def evaluate(self, time_s):
        """``sin`` of the sweep's phase: ``2 pi (f0 t + (f1 - f0) t^2 / (2 T))`` (linear) or
        ``2 pi f0 T / ln(f1 / f0) ((f1 / f0)^(t / T) - 1)`` (logarithmic), the definitions
        of ``scipy.signal.chirp``, written out so that the rig needs no scipy.signal."""
        t = np.asarray(time_s, float) - self.start_s
        inside = (t >= 0.0) & (t <= self.duration_s)
        f0, f1, span_s = self.start_hz, self.stop_hz, self.duration_s
        if self.method == "linear":
            phase = 2.0 * np.pi * (f0 * t + 0.5 * (f1 - f0) / span_s * t * t)
        elif f0 == f1:
            phase = 2.0 * np.pi * f0 * t
        else:
            beta = span_s / np.log(f1 / f0)
            phase = 2.0 * np.pi * beta * f0 * (np.power(f1 / f0, t / span_s) - 1.0)
        return np.where(inside, self.amplitude_v * np.cos(phase - np.pi / 2.0), 0.0)


@dataclasses.dataclass(frozen=True)
class Sum(Reference):
    parts: tuple[Reference, ...]

    def evaluate(self, time_s):
        return sum((p.evaluate(time_s) for p in self.parts), np.zeros(np.shape(time_s)))


_KINDS = {"constant": Constant, "step": Step, "triangle": Triangle, "staircase": Staircase,
          "sine": Sine, "chirp": Chirp}


def make_reference(spec) -> Reference:
    """Build a reference from a scenario mapping ``{kind: ..., <fields>}`` or a list of them.

    Unknown kinds and unknown fields are errors that name the offending key.
    """
    if isinstance(spec, Sequence) and not isinstance(spec, (str, bytes)):
        if not spec:
            raise ValueError("reference list is empty")
        return Sum(tuple(make_reference(s) for s in spec))
    if not isinstance(spec, Mapping):
        raise ValueError(f"reference must be a mapping with a 'kind', got {spec!r}")
    fields = dict(spec)
    kind = fields.pop("kind", None)
    if kind not in _KINDS:
        raise ValueError(f"reference kind must be one of {sorted(_KINDS)}, got {kind!r}")
    cls = _KINDS[kind]
    known = {f.name for f in dataclasses.fields(cls)}
    refuse_unknown_keys("reference", fields, known, what=f" for kind {kind!r}")
    try:
        return cls(**fields)
    except TypeError as err:  # a required field is missing
        raise ValueError(f"reference kind {kind!r}: {err}") from None
