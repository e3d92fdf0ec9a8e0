"""The rig's parameters: one schema for the ROS node, the launcher and scripts.

Every parameter is flat (ROS parameters do not nest): the reference, the events, the couplings
and the grating travel as JSON text. A rig carries one stage: ``STAGE_PARAMETERS`` (rates,
pacing, seed, the axes it carries, their couplings, the grating it scans) and, per axis,
``AXIS_PARAMETERS`` (plant, DAQ chain, reference, events, law, piezo front end). A rig of one
axis takes the axis parameters as they are named (``RIG_PARAMETERS``: the rig in the axis's
namespace); a rig of several axes ``x, y`` takes them prefixed, ``x.plant_preset``,
``y.scheme`` (``rig_schema``), and publishes each axis under ``/x/``, ``/y/``. Each parameter
declares its type, bounds, choices and whether it may change while the rig runs
(``RUNTIME_PARAMETERS``: the pacing ones); the ROS descriptors and the checks are made from
it. ``stage_settings(values)`` validates a full mapping and names the offending key and value
in a one-line ``ValueError`` (``nanopos_common.checks.ParameterError``); ``rig_settings`` is
the one-axis case. ``build_loop`` / ``build_stage_loop`` turn valid settings into a
``SampleLoop`` / ``StageLoop``.
"""
from __future__ import annotations

import dataclasses
import json
import math
from typing import Any, Mapping

from nanopos_common.checks import ParameterError, check_values, fail, refuse_unknown_keys
from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ, Parameter
from nanopos_controller.laws import LAWS, get_law
from nanopos_plant.chain import Coupling
from nanopos_plant.creep import Creep
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.hysteresis import Hysteresis
from nanopos_plant.modal import ModalPlant, Mode
from nanopos_plant.payload import make_event, resolve_events
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import make_reference
from nanopos_plant.topography import Grating

from .sample_loop import AxisSetup, SampleLoop, StageLoop

__all__ = ["STAGE_PARAMETERS", "AXIS_PARAMETERS", "RIG_PARAMETERS", "RUNTIME_PARAMETERS",
           "PACING_MODES", "RigSettings", "StageSettings", "rig_schema", "rig_settings",
           "stage_settings", "build_loop", "build_stage_loop"]

PACING_MODES = ("lockstep", "realtime", "fast")
LOCKSTEP_PEERS = ("estimator", "supervisor", "controller")
OWNER = "rig"

_POSITIVE = dict(minimum=0.0, exclusive_minimum=True)
_NOT_NEGATIVE = dict(minimum=0.0)
_FIXED = dict(read_only=True)   # set at start-up: the loop is built from it once

STAGE_PARAMETERS = (
    Parameter("sample_rate_hz", DEFAULT_SAMPLE_RATE_HZ, "rate of the real-time sample loop, Hz",
              minimum=1e3, maximum=1e6, **_FIXED),
    Parameter("block_size", 30, "samples per published block", minimum=1, maximum=100000,
              **_FIXED),
    Parameter("duration_s", 0.0, "simulated run length, s; 0 runs until stopped",
              **_NOT_NEGATIVE, **_FIXED),
    Parameter("pacing", "lockstep", "how blocks are paced", choices=PACING_MODES),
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
    Parameter("axes", [""], "the stage's axes this rig carries, each publishing under /AXIS/ "
              "(empty: one axis, in the rig's namespace)", **_FIXED),
    Parameter("couplings", "[]", "cross-couplings between the axes, JSON list of {from, to, "
              "gain_db, modes}", **_FIXED),
    Parameter("grating", "{}", "the sample a raster scan images, JSON {pitch, step_height, "
              "origin_x, origin_y} (empty: none; needs two axes)", **_FIXED),
)
AXIS_PARAMETERS = (
    Parameter("lockstep_peers", [""], "peers waited for per block (the controller only after "
              "a converged estimate)", choices=LOCKSTEP_PEERS),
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
    Parameter("hysteresis_loop_width", 0.0, "piezo hysteresis: widest opening of the loop a "
              "full-stroke triangle draws, over the output's peak-to-peak (0 = none; open-loop "
              "stacks 0.10-0.15; docs/stage_nonlinear.md)", minimum=0.0, maximum=0.5,
              exclusive_maximum=True, **_FIXED),
    Parameter("hysteresis_shape", 1.0, "how the plays' weights fall with their threshold "
              "(0 = even)", **_NOT_NEGATIVE, **_FIXED),
    Parameter("hysteresis_plays", 12, "play operators making the loop", minimum=1, maximum=64,
              **_FIXED),
    Parameter("hysteresis_feedforward", False, "run the hysteresis model's inverse between the "
              "law and the DAC (the compensator)", **_FIXED),
    Parameter("creep_per_decade", 0.0, "piezo creep after a held step, per decade of time, as a "
              "fraction of the step (0 = none; stacks 0.01-0.05)", minimum=0.0, maximum=0.2,
              **_FIXED),
    Parameter("creep_first_time_constant_s", 0.1, "where the creep's log law starts, s",
              **_POSITIVE, **_FIXED),
    Parameter("creep_decades", 4, "decades of time the creep's log law holds", minimum=1,
              maximum=8, **_FIXED),
)
RIG_PARAMETERS = STAGE_PARAMETERS + AXIS_PARAMETERS


def rig_schema(axes) -> tuple[Parameter, ...]:
    """The parameters of a rig carrying ``axes``: ``RIG_PARAMETERS`` for one unnamed axis,
    else the stage's and, per axis, the axis parameters named ``AXIS.NAME``."""
    names = [a for a in axes if a]
    if not names:
        return RIG_PARAMETERS
    return STAGE_PARAMETERS + tuple(dataclasses.replace(p, name=f"{axis}.{p.name}")
                                    for axis in names for p in AXIS_PARAMETERS)


RUNTIME_PARAMETERS = frozenset(p.name for p in RIG_PARAMETERS if not p.read_only)


@dataclasses.dataclass(frozen=True)
class RigSettings:
    """Validated settings of one axis, as if its rig carried it alone; ``values`` keeps the
    full checked parameter mapping of that axis (stage parameters included, unprefixed)."""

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
    hysteresis: Hysteresis | None = None
    creep: Creep | None = None
    hysteresis_feedforward: bool = False

    @property
    def total_blocks(self) -> int:
        """Blocks in the run, 0 when it runs until stopped."""
        if self.duration_s == 0:
            return 0
        return max(1, int(round(self.duration_s / (self.sample_time_s * self.block_size))))

    def axis_setup(self) -> AxisSetup:
        """The axis as the sample loop runs it."""
        law = get_law(self.values["scheme"])
        tuning = (law.params_from(self.tuning_names, self.tuning_values)
                  if self.tuning_names else None)
        return AxisSetup(self.plant, self.daq, self.reference, self.events,
                         self.values["scheme"], tuning, float(self.values["identification_std_v"]),
                         self.hysteresis, self.creep, self.hysteresis_feedforward)


@dataclasses.dataclass(frozen=True)
class StageSettings:
    """Validated settings of a rig: its stage and every axis it carries (``axes``: by name,
    ``""`` for the one axis of a rig in its axis's namespace)."""

    values: Mapping[str, Any]
    axes: Mapping[str, RigSettings]
    couplings: tuple[Coupling, ...]
    grating: Grating | None

    @property
    def first(self) -> RigSettings:
        """The first axis: the stage's rates, pacing and duration are every axis's."""
        return next(iter(self.axes.values()))

    def topic_prefix(self, axis: str) -> str:
        """Where an axis's topics go: relative to the rig for the one unnamed axis, else under
        ``/AXIS/``."""
        return "" if axis == "" else f"/{axis}/"


def stage_settings(values: Mapping[str, Any]) -> StageSettings:
    """Validate a rig's ``values`` (missing keys take defaults; unknown keys are errors).

    The stage's ``axes`` decide the schema (``rig_schema``); each parameter is checked against
    it; the rules here are those across parameters, and those that need the rig's own code
    (presets, JSON specs, control laws). A refusal is a ``ParameterError`` naming the key as
    the rig has it (``x.scheme``).
    """
    axes = values.get("axes", [""])
    if not isinstance(axes, (list, tuple)) or not all(isinstance(a, str) for a in axes):
        fail(OWNER, "axes", axes, "must be a list of axis names")
    names = [a for a in axes if a]
    for index, name in enumerate(names, start=1):
        if not name.isidentifier():
            fail(OWNER, "axes", name, "must be an identifier (it becomes a namespace)",
                 index=index)
    if len(set(names)) != len(names):
        fail(OWNER, "axes", list(axes), "must not name an axis twice")
    v = check_values(rig_schema(names), values, OWNER)
    for index, reader in enumerate(v["wait_for_readers"], start=1):
        if not reader.startswith("/"):
            fail(OWNER, "wait_for_readers", reader, "must be a fully qualified node name "
                 "(starting with /)", index=index)
    stage = {p.name: v[p.name] for p in STAGE_PARAMETERS}
    per_axis = {}
    for name in names or [""]:
        prefix = f"{name}." if name else ""
        axis_values = {**stage, **{p.name: v[prefix + p.name] for p in AXIS_PARAMETERS}}
        try:
            per_axis[name] = _axis_settings(axis_values)
        except ParameterError as err:
            raise ParameterError(OWNER, [prefix + k for k in err.keys], err.reason,
                                 *([err.value] if err.has_value else []),
                                 index=err.index) from None
    couplings = _json_value(v, "couplings", lambda spec: _couplings(spec, names, per_axis))
    grating = _json_value(v, "grating", lambda spec: _grating(spec, names))
    return StageSettings(v, per_axis, tuple(couplings), grating)


def rig_settings(values: Mapping[str, Any]) -> RigSettings:
    """Validate the ``values`` of a rig carrying one axis; see ``stage_settings``."""
    stage = stage_settings(values)
    if len(stage.axes) != 1 or "" not in stage.axes:
        fail(OWNER, "axes", values.get("axes"), "a one-axis rig names no axes "
             "(stage_settings reads a stage of several)")
    return stage.axes[""]


def _axis_settings(v: Mapping[str, Any]) -> RigSettings:
    sample_time_s = 1.0 / v["sample_rate_hz"]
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
    hysteresis = None
    if v["hysteresis_loop_width"] > 0:
        stroke_v = max(abs(v["dac_min_v"]), abs(v["dac_max_v"]))
        try:
            hysteresis = Hysteresis(v["hysteresis_loop_width"], stroke_v, v["hysteresis_shape"],
                                    v["hysteresis_plays"])
        except ValueError as err:
            fail(OWNER, "hysteresis_loop_width", v["hysteresis_loop_width"], str(err))
    elif v["hysteresis_feedforward"]:
        fail(OWNER, "hysteresis_feedforward", True, "needs a hysteresis model to invert "
             "(hysteresis_loop_width > 0)")
    creep = (Creep(v["creep_per_decade"], v["creep_first_time_constant_s"], v["creep_decades"])
             if v["creep_per_decade"] > 0 else None)
    return RigSettings(v, sample_time_s, v["block_size"], v["duration_s"], v["pacing"],
                       tuple(v["lockstep_peers"]), plant, daq, reference, tuple(events),
                       tuple(names), tuple(tuning), tuple(v["wait_for_readers"]),
                       v["clock_period_s"], v["scalars_period_s"], hysteresis, creep,
                       bool(v["hysteresis_feedforward"]))


def _couplings(spec, names, axes) -> list[Coupling]:
    if not isinstance(spec, list):
        raise ValueError(f"must be a list of couplings, got {spec!r}")
    if spec and len(names) < 2:
        raise ValueError("couplings need a stage of two axes or more")
    out = []
    for i, item in enumerate(spec, start=1):
        where = f"couplings[{i}]"
        if not isinstance(item, Mapping):
            raise ValueError(f"{where}: must be a mapping, got {item!r}")
        refuse_unknown_keys(where, item, ("from", "to", "gain_db", "modes"))
        ends = []
        for key in ("from", "to"):
            if item.get(key) not in names:
                raise ValueError(f"{where}.{key}: must be one of the axes {names}, "
                                 f"got {item.get(key)!r}")
            ends.append(names.index(item[key]))
        gain_db = item.get("gain_db")
        if isinstance(gain_db, bool) or not isinstance(gain_db, (int, float)) \
                or not -200.0 <= gain_db <= 0.0:
            raise ValueError(f"{where}.gain_db: must be a number in [-200, 0] dB, "
                             f"got {gain_db!r}")
        modes = item.get("modes", [1])
        n_modes = axes[item["from"]].plant.n_modes
        if not isinstance(modes, list) or not modes or not all(
                isinstance(m, int) and not isinstance(m, bool) and 1 <= m <= n_modes
                for m in modes):
            raise ValueError(f"{where}.modes: must be a list of mode numbers of axis "
                             f"{item['from']} (1..{n_modes}), got {modes!r}")
        out.append(Coupling(ends[0], ends[1], float(gain_db), tuple(modes)))
    return out


def _grating(spec, names) -> Grating | None:
    if not isinstance(spec, Mapping):
        raise ValueError(f"must be a mapping, got {spec!r}")
    if not spec:
        return None
    if len(names) < 2:
        raise ValueError("a grating is scanned by a stage of two axes (x, y) or more")
    refuse_unknown_keys("grating", spec, ("pitch", "step_height", "origin_x", "origin_y"))
    return Grating(**spec)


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
    """The sample loop of one axis."""
    setup = settings.axis_setup()
    return SampleLoop(setup.plant, setup.daq, settings.sample_time_s, setup.reference,
                      events=setup.events, seed=settings.values["seed"], scheme=setup.scheme,
                      tuning=setup.tuning, identification_std_v=setup.identification_std_v,
                      hysteresis=setup.hysteresis, creep=setup.creep,
                      hysteresis_feedforward=setup.hysteresis_feedforward)


def build_stage_loop(settings: StageSettings) -> StageLoop:
    """The sample loop of a stage: every axis the rig carries, in the order of ``axes``."""
    first = settings.first
    return StageLoop([axis.axis_setup() for axis in settings.axes.values()],
                     first.sample_time_s, couplings=settings.couplings,
                     seed=settings.values["seed"], grating=settings.grating)
