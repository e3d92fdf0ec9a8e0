"""Scheduled changes of the stage: payload events and explicit set-mode events.

A payload of ``added_mass_ratio = dm / m`` on the affected modes scales ``omega_n**2`` and
``sigma**2`` by ``m / (m + dm)`` and ``zeta`` by its square root (see ``modal.payload_scaled``);
a negative ratio removes mass. A set-mode event replaces some parameters of one mode.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Mapping

from nanopos_common.checks import finite, refuse_unknown_keys

from .modal import ModalPlant, Mode, payload_scaled

__all__ = ["PayloadEvent", "SetModeEvent", "make_event", "resolve_events"]


_PAYLOAD_KEYS = ("kind", "time_s", "modes", "added_mass_ratio", "first_mode_frequency_hz")
_SET_MODE_KEYS = ("kind", "time_s", "mode", "omega_n_rad_s", "zeta", "sigma")


def _number(key, value):
    return finite(f"events.{key}", value)


@dataclasses.dataclass(frozen=True)
class PayloadEvent:
    time_s: float
    added_mass_ratio: float
    modes: tuple[int, ...] = (1,)

    def __post_init__(self):
        if self.time_s < 0:
            raise ValueError(f"events.time_s must be >= 0, got {self.time_s!r}")
        if not self.added_mass_ratio > -1.0:
            raise ValueError(f"events.added_mass_ratio must be > -1 (dm/m), got "
                             f"{self.added_mass_ratio!r}")

    @property
    def reason(self) -> str:
        verb = "added" if self.added_mass_ratio >= 0 else "removed"
        return (f"payload event at {self.time_s:g} s: {abs(self.added_mass_ratio):g} x mass "
                f"{verb} on modes {list(self.modes)}")

    def apply(self, plant: ModalPlant) -> ModalPlant:
        ratio = 1.0 / (1.0 + self.added_mass_ratio)
        for index in self.modes:
            if not 1 <= index <= plant.n_modes:
                raise ValueError(f"events.modes: mode {index} out of range 1..{plant.n_modes}")
            plant = plant.with_mode(index - 1, payload_scaled(plant.modes[index - 1], ratio))
        return plant


@dataclasses.dataclass(frozen=True)
class SetModeEvent:
    time_s: float
    mode: int
    omega_n_rad_s: float | None = None
    zeta: float | None = None
    sigma: float | None = None

    @property
    def reason(self) -> str:
        return f"set-mode event at {self.time_s:g} s on mode {self.mode}"

    def apply(self, plant: ModalPlant) -> ModalPlant:
        if not 1 <= self.mode <= plant.n_modes:
            raise ValueError(f"events.mode: mode {self.mode} out of range 1..{plant.n_modes}")
        old = plant.modes[self.mode - 1]
        new = Mode(old.omega_n_rad_s if self.omega_n_rad_s is None else self.omega_n_rad_s,
                   old.zeta if self.zeta is None else self.zeta,
                   old.sigma if self.sigma is None else self.sigma)
        return plant.with_mode(self.mode - 1, new)


def make_event(spec: Mapping):
    """An event from a scenario mapping; ``kind`` is ``payload`` or ``set_mode``.

    A payload may give ``first_mode_frequency_hz`` instead of ``added_mass_ratio``: the ratio
    that moves mode 1 of ``plant`` there is then worked out by ``resolve``.
    """
    if not isinstance(spec, Mapping):
        raise ValueError(f"events entries must be mappings, got {spec!r}")
    fields = dict(spec)
    kind = fields.pop("kind", "payload")
    if "time_s" not in fields:
        raise ValueError("events.time_s is required")
    time_s = _number("time_s", fields.pop("time_s"))
    if kind == "payload":
        modes = fields.pop("modes", [1])
        if not isinstance(modes, list) or not modes or not all(
                isinstance(m, int) and not isinstance(m, bool) and m >= 1 for m in modes):
            raise ValueError(f"events.modes must be a list of mode numbers >= 1, got {modes!r}")
        if "added_mass_ratio" in fields:
            ratio = _number("added_mass_ratio", fields.pop("added_mass_ratio"))
        elif "first_mode_frequency_hz" in fields:
            ratio = None
            target_hz = _number("first_mode_frequency_hz", fields.pop("first_mode_frequency_hz"))
            if target_hz <= 0:
                raise ValueError(f"events.first_mode_frequency_hz must be > 0, got {target_hz}")
        else:
            raise ValueError("events: a payload needs added_mass_ratio or first_mode_frequency_hz")
        refuse_unknown_keys("events", fields, _PAYLOAD_KEYS, what=" for a payload event")
        if ratio is None:
            return _PendingPayload(time_s, target_hz, tuple(modes))
        return PayloadEvent(time_s, ratio, tuple(modes))
    if kind == "set_mode":
        mode = fields.pop("mode", None)
        if isinstance(mode, bool) or not isinstance(mode, int) or mode < 1:
            raise ValueError(f"events.mode must be a mode number >= 1, got {mode!r}")
        values = {k: _number(k, fields.pop(k)) for k in ("omega_n_rad_s", "zeta", "sigma")
                  if k in fields}
        refuse_unknown_keys("events", fields, _SET_MODE_KEYS, what=" for a set_mode event")
        return SetModeEvent(time_s, mode, **values)
    raise ValueError(f"events.kind must be payload or set_mode, got {kind!r}")


@dataclasses.dataclass(frozen=True)
class _PendingPayload:
    """A payload given by the first-mode frequency it produces; ``resolve`` turns it into a
    ``PayloadEvent`` once the plant it acts on is known."""

    time_s: float
    first_mode_frequency_hz: float
    modes: tuple[int, ...]

    def resolve(self, plant: ModalPlant) -> PayloadEvent:
        f1_hz = plant.modes[0].omega_n_rad_s / (2 * math.pi)
        ratio = (f1_hz / self.first_mode_frequency_hz) ** 2 - 1.0
        return PayloadEvent(self.time_s, ratio, self.modes)


def resolve_events(events, plant: ModalPlant) -> list:
    """Events sorted by time, frequency-given payloads resolved against the plant in force."""
    resolved = []
    for event in sorted(events, key=lambda e: e.time_s):
        if isinstance(event, _PendingPayload):
            event = event.resolve(plant)
        plant = event.apply(plant)
        resolved.append(event)
    return resolved
