"""The rig's parameters: one schema for the ROS node, the launcher and scripts.

Every parameter is flat (ROS parameters do not nest): the reference and the event list travel
as JSON text. ``rig_settings(values)`` validates a full mapping and names the offending key and
value in a one-line ``ValueError``; ``build_loop`` turns valid settings into a ``SampleLoop``.
"""
from __future__ import annotations

import dataclasses
import json
import math
from typing import Any, Mapping

from nanopos_common.schema import Parameter
from nanopos_controller.kernels import get_law

from .daq import Converter, DaqChain
from .modal import ModalPlant, Mode
from .payload import make_event, resolve_events
from .presets import load_plant
from .reference import make_reference
from .sample_loop import SampleLoop

__all__ = ["RIG_PARAMETERS", "RUNTIME_PARAMETERS", "PACING_MODES", "RigSettings",
           "rig_settings", "build_loop"]

PACING_MODES = ("lockstep", "realtime", "fast")
LOCKSTEP_PEERS = ("estimator", "supervisor", "controller")


RIG_PARAMETERS = (
    Parameter("sample_rate_hz", 30000.0, "rate of the real-time sample loop, Hz (1 kHz..1 MHz)"),
    Parameter("block_size", 30, "samples per published block (1..100000)"),
    Parameter("duration_s", 0.0, "simulated run length, s; 0 runs until stopped"),
    Parameter("pacing", "lockstep", "lockstep | realtime | fast"),
    Parameter("lockstep_peers", [""], "peers waited for per block: estimator, supervisor, "
                 "controller (the controller only after a converged estimate)"),
    Parameter("lockstep_timeout_s", 5.0, "wall time a lockstep peer may take before the rig "
                 "stops waiting for it (until it answers again)"),
    Parameter("wait_for_subscribers", 0, "sensor subscribers to wait for before block 0"),
    Parameter("startup_timeout_s", 30.0, "wall time to wait for subscribers and peers"),
    Parameter("seed", 0, "seed of the sensor and identification noise streams"),
    Parameter("plant_preset", "seed000_x", "config/plants preset; empty to use mode_* arrays"),
    Parameter("mode_frequency_hz", [0.0], "natural frequency of each mode, Hz (no preset)"),
    Parameter("mode_zeta", [0.0], "damping ratio of each mode (no preset)"),
    Parameter("mode_sigma", [0.0], "gain sigma of each mode (no preset)"),
    Parameter("dac_bits", 16, "DAC resolution, bits (0 = ideal)"),
    Parameter("dac_min_v", -10.0, "DAC range low end, V"),
    Parameter("dac_max_v", 10.0, "DAC range high end, V"),
    Parameter("adc_bits", 16, "ADC resolution, bits (0 = ideal)"),
    Parameter("adc_min_v", -10.0, "ADC range low end, V"),
    Parameter("adc_max_v", 10.0, "ADC range high end, V"),
    Parameter("amplifier_gain", 1.0, "amplifier gain, V/V"),
    Parameter("amplifier_limit_v", 1.0e9, "amplifier output limit, V"),
    Parameter("sensor_gain_v_per_unit", 1.0, "sensor gain, V per stage output unit"),
    Parameter("sensor_noise_std_v", 0.0, "white sensor noise, V RMS"),
    Parameter("reconstruction_cutoff_hz", 0.0, "2nd-order Butterworth after the DAC, Hz (0 = none)"),
    Parameter("anti_aliasing_cutoff_hz", 0.0, "2nd-order Butterworth before the ADC, Hz (0 = none)"),
    Parameter("reference", '{"kind": "step", "amplitude_v": 0.2}', "reference spec, JSON"),
    Parameter("events", "[]", "payload / set_mode events, JSON list"),
    Parameter("identification_std_v", 0.0, "Gaussian identification noise on the reference, V"),
    Parameter("scheme", "open_loop", "control law the rig starts with"),
    Parameter("tuning_names", [""], "gain names of the initial tuning (empty: law defaults)"),
    Parameter("tuning_values", [0.0], "gain values of the initial tuning"),
)
RUNTIME_PARAMETERS = frozenset({"pacing", "lockstep_peers", "lockstep_timeout_s"})
_DEFAULTS = {p.name: p.default for p in RIG_PARAMETERS}


def _fail(key, value, why):
    raise ValueError(f"rig parameter {key}: {why}, got {value!r}")


def _number(values, key, lo=-math.inf, hi=math.inf, *, strict_lo=False):
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        _fail(key, value, "must be a finite number")
    if value < lo or value > hi or (strict_lo and value <= lo):
        bound = f"> {lo:g}" if strict_lo else f">= {lo:g}"
        _fail(key, value, f"must be {bound}" + (f" and <= {hi:g}" if hi < math.inf else ""))
    return float(value)


def _integer(values, key, lo, hi):
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        _fail(key, value, f"must be an integer in {lo}..{hi}")
    return value


def _strings(values, key):
    value = values[key]
    if isinstance(value, str) or not all(isinstance(v, str) for v in value):
        _fail(key, value, "must be a list of strings")
    return [v for v in value if v]


def _floats(values, key):
    value = values[key]
    if isinstance(value, (str, bytes)) or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        _fail(key, value, "must be a list of numbers")
    return [float(v) for v in value]


@dataclasses.dataclass(frozen=True)
class RigSettings:
    """Validated rig settings; ``values`` keeps the raw parameter mapping."""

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

    @property
    def total_blocks(self) -> int:
        """Blocks in the run, 0 when it runs until stopped."""
        if self.duration_s == 0:
            return 0
        return max(1, int(round(self.duration_s / (self.sample_time_s * self.block_size))))


def rig_settings(values: Mapping[str, Any]) -> RigSettings:
    """Validate ``values`` (missing keys take defaults; unknown keys are errors)."""
    unknown = sorted(set(values) - set(_DEFAULTS))
    if unknown:
        raise ValueError(f"rig parameter {unknown[0]}: unknown parameter")
    v = {**_DEFAULTS, **values}
    rate_hz = _number(v, "sample_rate_hz", 1e3, 1e6)
    block_size = _integer(v, "block_size", 1, 100000)
    duration_s = _number(v, "duration_s", 0.0)
    if v["pacing"] not in PACING_MODES:
        _fail("pacing", v["pacing"], f"must be one of {', '.join(PACING_MODES)}")
    peers = _strings(v, "lockstep_peers")
    for peer in peers:
        if peer not in LOCKSTEP_PEERS:
            _fail("lockstep_peers", peer, f"must name peers among {', '.join(LOCKSTEP_PEERS)}")
    _number(v, "lockstep_timeout_s", 0.0, strict_lo=True)
    _integer(v, "wait_for_subscribers", 0, 64)
    _number(v, "startup_timeout_s", 0.0, strict_lo=True)
    _integer(v, "seed", 0, 2**63 - 1)
    if not isinstance(v["plant_preset"], str):
        _fail("plant_preset", v["plant_preset"], "must be a string")
    plant = _plant(v)
    try:
        daq = DaqChain(
            dac=_converter(v, "dac"), adc=_converter(v, "adc"),
            amplifier_gain=_number(v, "amplifier_gain", 0.0, strict_lo=True),
            amplifier_limit_v=_number(v, "amplifier_limit_v", 0.0, strict_lo=True),
            sensor_gain_v_per_unit=_number(v, "sensor_gain_v_per_unit", 0.0, strict_lo=True),
            sensor_noise_std_v=_number(v, "sensor_noise_std_v", 0.0),
            reconstruction_cutoff_hz=_number(v, "reconstruction_cutoff_hz", 0.0),
            anti_aliasing_cutoff_hz=_number(v, "anti_aliasing_cutoff_hz", 0.0))
        daq.check_sample_time(1.0 / rate_hz)
    except ValueError as err:
        message = str(err)
        raise ValueError(message if message.startswith("rig parameter") else
                         f"rig parameter {message}") from None
    reference = _json_value(v, "reference", make_reference)
    events = _json_value(v, "events", lambda spec: _events(spec, plant))
    _number(v, "identification_std_v", 0.0)
    try:
        law = get_law(v["scheme"])
    except ValueError as err:
        _fail("scheme", v["scheme"], str(err).split(",")[0])
    names = _strings(v, "tuning_names")
    tuning = _floats(v, "tuning_values") if names else []
    if names:
        try:
            law.params_from(names, tuning)
        except ValueError as err:
            _fail("tuning_values", tuning, str(err))
    return RigSettings(dict(v), 1.0 / rate_hz, block_size, duration_s, v["pacing"], tuple(peers),
                       plant, daq, reference, tuple(events), tuple(names), tuple(tuning))


def _converter(v, prefix: str) -> Converter:
    bits = _integer(v, f"{prefix}_bits", 0, 32)
    lo, hi = _number(v, f"{prefix}_min_v"), _number(v, f"{prefix}_max_v")
    if not lo < hi:
        _fail(f"{prefix}_min_v/{prefix}_max_v", [lo, hi], "must have min < max")
    return Converter(bits, lo, hi)


def _plant(v) -> ModalPlant:
    if v["plant_preset"]:
        try:
            return load_plant(v["plant_preset"])
        except ValueError as err:
            _fail("plant_preset", v["plant_preset"], str(err))
    freq, zeta, sigma = (_floats(v, k) for k in ("mode_frequency_hz", "mode_zeta", "mode_sigma"))
    if not freq or not len(freq) == len(zeta) == len(sigma):
        _fail("mode_frequency_hz", freq, "needs one entry per mode in mode_frequency_hz, "
              "mode_zeta and mode_sigma (or a plant_preset)")
    modes = []
    for i, (f, z, s) in enumerate(zip(freq, zeta, sigma), start=1):
        try:
            modes.append(Mode(2 * math.pi * f, z, s))
        except ValueError as err:
            _fail(f"mode_*[{i}]", (f, z, s), str(err))
    return ModalPlant(tuple(modes))


def _json_value(v, key, build):
    text = v[key]
    if not isinstance(text, str):
        _fail(key, text, "must be JSON text")
    try:
        spec = json.loads(text)
    except json.JSONDecodeError as err:
        _fail(key, text, f"is not valid JSON ({err.msg} at char {err.pos})")
    try:
        return build(spec)
    except ValueError as err:
        raise ValueError(f"rig parameter {key}: {err}") from None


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
