"""The rig's parameters: one schema for the ROS node, the launcher and scripts.

Every parameter is flat (ROS parameters do not nest): the reference and the event list travel
as JSON text. ``RIG_PARAMETERS`` declares each parameter's type, bounds, choices and whether it
may change while the rig runs (``RUNTIME_PARAMETERS``: the pacing ones); the ROS descriptors and
the checks are made from it. ``rig_settings(values)`` validates a full mapping and names the
offending key and value in a one-line ``ValueError`` (``nanopos_common.checks.ParameterError``);
``build_loop`` turns valid settings into a ``SampleLoop``.
"""
from __future__ import annotations

import dataclasses
import json
import math
from typing import Any, Mapping

from nanopos_common.checks import ParameterError, check_values, fail
from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ, Parameter
from nanopos_controller.laws import LAWS, get_law
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.modal import ModalPlant, Mode
from nanopos_plant.payload import make_event, resolve_events
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import make_reference

from .sample_loop import SampleLoop

__all__ = ["RIG_PARAMETERS", "RUNTIME_PARAMETERS", "PACING_MODES", "RigSettings",
           "rig_settings", "build_loop"]

PACING_MODES = ("lockstep", "realtime", "fast")
LOCKSTEP_PEERS = ("estimator", "supervisor", "controller")
OWNER = "rig"

_POSITIVE = dict(minimum=0.0, exclusive_minimum=True)
_NOT_NEGATIVE = dict(minimum=0.0)
_FIXED = dict(read_only=True)   # set at start-up: the loop is built from it once

RIG_PARAMETERS = (
    Parameter("sample_rate_hz", DEFAULT_SAMPLE_RATE_HZ, "rate of the real-time sample loop, Hz",
              minimum=1e3, maximum=1e6, **_FIXED),
    Parameter("block_size", 30, "samples per published block", minimum=1, maximum=100000,
              **_FIXED),
    Parameter("duration_s", 0.0, "simulated run length, s; 0 runs until stopped",
              **_NOT_NEGATIVE, **_FIXED),
    Parameter("pacing", "lockstep", "how blocks are paced", choices=PACING_MODES),
    Parameter("lockstep_peers", [""], "peers waited for per block (the controller only after "
              "a converged estimate)", choices=LOCKSTEP_PEERS),
    Parameter("lockstep_timeout_s", 5.0, "wall time a lockstep peer may take before the rig "
              "stops waiting for it (until it answers again)", **_POSITIVE),
    Parameter("wait_for_readers", [""], "fully qualified names of the nodes (e.g. /recorder) "
              "that must have matched every publisher of the run they read before block 0",
              **_FIXED),
    Parameter("startup_timeout_s", 30.0, "wall time to wait for the peers and named readers",
              **_POSITIVE, **_FIXED),
    Parameter("clock_period_s", 0.01, "/clock is published at most this often, simulated s "
              "(0 = every block)", **_NOT_NEGATIVE, **_FIXED),
    Parameter("scalars_period_s", 0.01, "scalars are published at most this often, simulated s "
              "(0 = every block)", **_NOT_NEGATIVE, **_FIXED),
    Parameter("seed", 0, "seed of the sensor and identification noise streams",
              minimum=0, maximum=2**63 - 1, **_FIXED),
    Parameter("plant_preset", "seed000_x", "config/plants preset; empty to use mode_* arrays",
              **_FIXED),
    Parameter("mode_frequency_hz", [0.0], "natural frequency of each mode, Hz (no preset)",
              **_POSITIVE, **_FIXED),
    Parameter("mode_zeta", [0.0], "damping ratio of each mode (no preset)",
              **_POSITIVE, maximum=1.0, exclusive_maximum=True, **_FIXED),
    Parameter("mode_sigma", [0.0], "gain sigma of each mode (no preset)", **_POSITIVE,
              **_FIXED),
    Parameter("dac_bits", 16, "DAC resolution, bits (0 = ideal)", minimum=0, maximum=32,
              **_FIXED),
    Parameter("dac_min_v", -10.0, "DAC range low end, V", **_FIXED),
    Parameter("dac_max_v", 10.0, "DAC range high end, V", **_FIXED),
    Parameter("adc_bits", 16, "ADC resolution, bits (0 = ideal)", minimum=0, maximum=32,
              **_FIXED),
    Parameter("adc_min_v", -10.0, "ADC range low end, V", **_FIXED),
    Parameter("adc_max_v", 10.0, "ADC range high end, V", **_FIXED),
    Parameter("amplifier_gain", 1.0, "amplifier gain, V/V", **_POSITIVE, **_FIXED),
    Parameter("amplifier_limit_v", 1.0e9, "amplifier output limit, V", **_POSITIVE, **_FIXED),
    Parameter("sensor_gain_v_per_unit", 1.0, "sensor gain, V per stage output unit",
              **_POSITIVE, **_FIXED),
    Parameter("sensor_noise_std_v", 0.0, "white sensor noise, V RMS", **_NOT_NEGATIVE,
              **_FIXED),
    Parameter("reconstruction_cutoff_hz", 0.0, "2nd-order Butterworth after the DAC, Hz "
              "(0 = none; at most the Nyquist frequency)", **_NOT_NEGATIVE, **_FIXED),
    Parameter("anti_aliasing_cutoff_hz", 0.0, "2nd-order Butterworth before the ADC, Hz "
              "(0 = none; at most the Nyquist frequency)", **_NOT_NEGATIVE, **_FIXED),
    Parameter("reference", '{"kind": "step", "amplitude_v": 0.2}', "reference spec, JSON",
              **_FIXED),
    Parameter("events", "[]", "payload / set_mode events, JSON list", **_FIXED),
    Parameter("identification_std_v", 0.0, "Gaussian identification noise on the reference, V",
              **_NOT_NEGATIVE, **_FIXED),
    Parameter("scheme", "open_loop", "control law the rig starts with",
              choices=tuple(sorted(LAWS)), **_FIXED),
    Parameter("tuning_names", [""], "gain names of the initial tuning (empty: law defaults)",
              **_FIXED),
    Parameter("tuning_values", [0.0], "gain values of the initial tuning, one per name",
              **_FIXED),
)
RUNTIME_PARAMETERS = frozenset(p.name for p in RIG_PARAMETERS if not p.read_only)


@dataclasses.dataclass(frozen=True)
class RigSettings:
    """Validated rig settings; ``values`` keeps the full checked parameter mapping."""

    values: Mapping[str, Any]
    sample_time_s: float
    block_size: int
    duration_s: float
    pacing: str
    lockstep_peers: tuple[str, ...]
    plant: ModalPlant
    daq: DaqChain
    reference: Any
    events: tuple
    tuning_names: tuple[str, ...]
    tuning_values: tuple[float, ...]
    wait_for_readers: tuple[str, ...] = ()
    clock_period_s: float = 0.01
    scalars_period_s: float = 0.01

    @property
    def total_blocks(self) -> int:
        """Blocks in the run, 0 when it runs until stopped."""
        if self.duration_s == 0:
            return 0
        return max(1, int(round(self.duration_s / (self.sample_time_s * self.block_size))))


def rig_settings(values: Mapping[str, Any]) -> RigSettings:
    """Validate ``values`` (missing keys take defaults; unknown keys are errors).

    Each parameter is checked against ``RIG_PARAMETERS``; the rules here are those across
    parameters, and those that need the rig's own code (presets, JSON specs, control laws).
    A refusal is a ``nanopos_common.checks.ParameterError`` naming the key.
    """
    v = check_values(RIG_PARAMETERS, values, OWNER)
    sample_time_s = 1.0 / v["sample_rate_hz"]
    for index, reader in enumerate(v["wait_for_readers"], start=1):
        if not reader.startswith("/"):
            fail(OWNER, "wait_for_readers", reader, "must be a fully qualified node name "
                 "(starting with /)", index=index)
    plant = _plant(v)
    nyquist_hz = v["sample_rate_hz"] / 2
    for key in ("reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz"):
        if v[key] > nyquist_hz:
            fail(OWNER, key, v[key], f"must be below the Nyquist frequency {nyquist_hz:g} Hz")
    daq = DaqChain(dac=_converter(v, "dac"), adc=_converter(v, "adc"),
                   amplifier_gain=v["amplifier_gain"],
                   amplifier_limit_v=v["amplifier_limit_v"],
                   sensor_gain_v_per_unit=v["sensor_gain_v_per_unit"],
                   sensor_noise_std_v=v["sensor_noise_std_v"],
                   reconstruction_cutoff_hz=v["reconstruction_cutoff_hz"],
                   anti_aliasing_cutoff_hz=v["anti_aliasing_cutoff_hz"])
    reference = _json_value(v, "reference", make_reference)
    events = _json_value(v, "events", lambda spec: _events(spec, plant))
    names = v["tuning_names"]
    tuning = v["tuning_values"] if names else []
    if names:
        if len(tuning) != len(names):
            fail(OWNER, "tuning_values", tuning,
                 f"needs one value per name of tuning_names ({len(names)})")
        try:
            get_law(v["scheme"]).params_from(names, tuning)
        except ValueError as err:
            fail(OWNER, "tuning_names", names, str(err))
    return RigSettings(v, sample_time_s, v["block_size"], v["duration_s"], v["pacing"],
                       tuple(v["lockstep_peers"]), plant, daq, reference, tuple(events),
                       tuple(names), tuple(tuning), tuple(v["wait_for_readers"]),
                       v["clock_period_s"], v["scalars_period_s"])


def _converter(v, prefix: str) -> Converter:
    lo, hi = v[f"{prefix}_min_v"], v[f"{prefix}_max_v"]
    if not lo < hi:
        fail(OWNER, (f"{prefix}_min_v", f"{prefix}_max_v"), [lo, hi], "must have min < max")
    return Converter(v[f"{prefix}_bits"], lo, hi)


def _plant(v) -> ModalPlant:
    if v["plant_preset"]:
        try:
            return load_plant(v["plant_preset"])
        except ValueError as err:
            fail(OWNER, "plant_preset", v["plant_preset"], str(err))
    freq, zeta, sigma = (v[k] for k in ("mode_frequency_hz", "mode_zeta", "mode_sigma"))
    if not freq or not len(freq) == len(zeta) == len(sigma):
        fail(OWNER, "mode_frequency_hz", freq, "needs one entry per mode in mode_frequency_hz, "
             "mode_zeta and mode_sigma (or a plant_preset)")
    # each entry is within the bounds of a Mode already (RIG_PARAMETERS)
    return ModalPlant(tuple(Mode(2 * math.pi * f, z, s) for f, z, s in zip(freq, zeta, sigma)))


def _json_value(v, key, build):
    text = v[key]
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as err:
        fail(OWNER, key, text, f"is not valid JSON ({err.msg} at char {err.pos})")
    try:
        return build(spec)
    except ValueError as err:
        raise ParameterError(OWNER, key, str(err)) from None


def _events(spec, plant):
    if not isinstance(spec, list):
        raise ValueError(f"must be a list of events, got {spec!r}")
    return resolve_events([make_event(e) for e in spec], plant)


def build_loop(settings: RigSettings) -> SampleLoop:
    """The sample loop the settings describe."""
    v = settings.values
    law = get_law(v["scheme"])
    tuning = (law.params_from(settings.tuning_names, settings.tuning_values)
              if settings.tuning_names else None)
    return SampleLoop(settings.plant, settings.daq, settings.sample_time_s, settings.reference,
                      events=settings.events, seed=v["seed"], scheme=v["scheme"], tuning=tuning,
                      identification_std_v=float(v["identification_std_v"]))
