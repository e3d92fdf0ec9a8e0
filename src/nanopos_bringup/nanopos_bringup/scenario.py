"""Scenario files (``config/scenarios/*.yaml``): what a run is, turned into per-node parameters.

A scenario names a duration, a seed, the pacing and one or more axes. Each axis has a ``rig``
section (stage, rates, DAQ chain, reference, payload events, initial control law) and optional
sections for the nodes that run beside it. Unknown keys are errors naming the key's full path;
every value is validated by the schema of the node that takes it, so a scenario that loads is
one every node accepts, and a refused value is named where the scenario wrote it
(``axes.x.rig.daq.dac_bits``, ``axes.x.rig.plant[2].zeta``), not by the node's parameter. The
rig's parameters are validated first: what the other sections take from the rig (sample rate,
DAC range, filters) and a ``tune_for`` tuning are derived from valid values only.

Layout::

    description: text
    duration_s: 0.3            # simulated seconds
    seed: 1
    pacing: lockstep           # lockstep | realtime | fast
    record: true               # record every topic of the graph
    compose: true              # each axis's nodes in one process (nanopos_bringup.container);
                               # false: a process per node (nanopos launch --processes);
                               # default: true, false in realtime pacing
    axes:
      x:                       # the namespace /x
        rig:
          plant: seed000_x     # a preset of config/plants, or a list of {frequency_hz, zeta, sigma}
          sample_rate_hz: 30000
          block_size: 30
          daq: {dac_bits: 16, sensor_noise_std_v: 1e-4, ...}   # the rig's DAQ parameters
          reference: {kind: step, amplitude_v: 0.2}
          events: [{time_s: 0.1, first_mode_frequency_hz: 505}]
          scheme: open_loop
          tuning: {k_ff: 1.0}
          hysteresis: {loop_width: 0.12, shape: 1.0}     # the piezo's front end (default: none)
          creep: {per_decade: 0.02}
    stages:                    # axes carried by one rig: one sample loop, one DAQ
      xy:                      # the rig /xy/rig; its axes publish under /x/, /y/
        preset: seed000_xy_piezo   # config/stages: each axis's plant, DAQ, hysteresis, creep
                                   # and the couplings, as defaults for what is written here
        axes: [x, y]
        couplings: [{from: x, to: y, gain_db: -30, modes: [1]}]
        grating: {pitch: 2.0, step_height: 1.0}        # the sample a raster scan images

The axes of a stage share its rate, block size and pacing (one sample loop); each keeps its
own plant, DAQ chain, reference, law and peers.
"""
from __future__ import annotations

import dataclasses
import json
import pathlib
from typing import Any, Callable, Mapping

import yaml

from nanopos_common.checks import ParameterError, refuse_unknown_keys
from nanopos_common.estimation_methods import identification_by_forgetting_factor
from nanopos_common.paths import config_dir
from nanopos_controller.controller_settings import CONTROLLER_PARAMETERS, controller_settings
from nanopos_controller.laws import get_law
from nanopos_controller.poedm import check_identification_threshold
from nanopos_controller.retune import RigContext, check_tuning, tuning_for
from nanopos_controller.supervisor_settings import SUPERVISOR_PARAMETERS, supervisor_settings
from nanopos_estimator.estimator_settings import ESTIMATOR_PARAMETERS, estimator_settings
from nanopos_estimator.rls import make_settings as vff_settings
from nanopos_plant.presets import load_plant
from nanopos_rig.rig_settings import (
    AXIS_PARAMETERS,
    PACING_MODES,
    RIG_PARAMETERS,
    STAGE_PARAMETERS,
    RigSettings,
    rig_schema,
    rig_settings,
    stage_settings,
)

__all__ = ["NodeLaunch", "Scenario", "load_scenario", "scenario_from_mapping", "GRAPH_TOPICS"]

_TOP_KEYS = {"description", "duration_s", "seed", "pacing", "record", "compose", "axes",
             "stages"}
_RIG_KEYS = {"plant", "sample_rate_hz", "block_size", "daq", "reference", "events",
             "identification_std_v", "scheme", "tuning", "lockstep_timeout_s", "hysteresis",
             "creep"}
_STAGE_KEYS = {"axes", "couplings", "grating", "preset"}
_PRESET_KEYS = {"axes", "couplings"}
_PRESET_RIG_KEYS = {"plant", "daq", "hysteresis", "creep"}
_HYSTERESIS_KEYS = {"loop_width": "hysteresis_loop_width", "shape": "hysteresis_shape",
                    "plays": "hysteresis_plays", "feedforward": "hysteresis_feedforward"}
_CREEP_KEYS = {"per_decade": "creep_per_decade",
               "first_time_constant_s": "creep_first_time_constant_s",
               "decades": "creep_decades"}
_DAQ_KEYS = {"dac_bits", "dac_min_v", "dac_max_v", "adc_bits", "adc_min_v", "adc_max_v",
             "amplifier_gain", "amplifier_limit_v", "sensor_gain_v_per_unit",
             "sensor_noise_std_v", "reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz"}


@dataclasses.dataclass(frozen=True)
class NodeSection:
    """An axis section besides ``rig``: the node it starts and how its parameters are made.

    ``derive`` takes the rig's settings and returns the parameters this node takes from the rig
    (sample rate, DAC range, filters, the controller's ``sigma_tolerance`` on a hysteretic
    stage), so that a scenario says them once.
    """

    package: str
    executable: str
    peer: str                 # the rig's lockstep peer name
    schema: tuple
    validate: Callable[[Mapping[str, Any]], Any]
    derive: Callable[[RigSettings], dict]


_RIG_CONTEXT_KEYS = ("sample_rate_hz", "dac_min_v", "dac_max_v", "reconstruction_cutoff_hz",
                     "anti_aliasing_cutoff_hz")   # what RigContext.from_rig reads of a rig


def stage_sigma_tolerance(rig: RigSettings) -> float:
    """The relative sigma error a rig's stage leaves a linear estimate: its hysteresis's
    (``Hysteresis.sigma_tolerance``, 0.18 for the presets' 12 % loop), 0 for a linear
    stage; the default of the axis's controller's ``sigma_tolerance``."""
    return 0.0 if rig.hysteresis is None else rig.hysteresis.sigma_tolerance()


def _controller_from_rig(rig: RigSettings) -> dict:
    derived = {key: rig.values[key] for key in _RIG_CONTEXT_KEYS}
    if rig.hysteresis is not None:   # a linear stage's controller keeps the default, 0
        derived["sigma_tolerance"] = stage_sigma_tolerance(rig)
    return derived


def _estimator_from_rig(rig: RigSettings) -> dict:
    return {"sample_rate_hz": rig.values["sample_rate_hz"]}


def _supervisor_from_rig(rig: RigSettings) -> dict:
    return {}


NODE_SECTIONS: dict[str, NodeSection] = {
    "estimator": NodeSection("nanopos_estimator", "estimator", "estimator",
                             ESTIMATOR_PARAMETERS, estimator_settings, _estimator_from_rig),
    "controller": NodeSection("nanopos_controller", "controller", "controller",
                              CONTROLLER_PARAMETERS, controller_settings, _controller_from_rig),
    "supervisor": NodeSection("nanopos_controller", "supervisor", "supervisor",
                              SUPERVISOR_PARAMETERS, supervisor_settings, _supervisor_from_rig),
}

# Topics of one axis and their types, relative to the axis namespace.
GRAPH_TOPICS = {
    "sensor": "nanopos_interfaces/msg/SensorBlock",
    "scalars": "nanopos_interfaces/msg/BlockScalars",
    "truth": "nanopos_interfaces/msg/ModalParameters",
    "estimate": "nanopos_interfaces/msg/ParameterEstimate",
    "tuning": "nanopos_interfaces/msg/ControllerTuning",
    "mode": "nanopos_interfaces/msg/SupervisorMode",
    "diagnostics": "diagnostic_msgs/msg/DiagnosticArray",
}


@dataclasses.dataclass(frozen=True)
class NodeLaunch:
    """One process of the run: ``package``'s ``executable`` as ``namespace/name``."""

    package: str
    executable: str
    name: str
    namespace: str
    parameters: Mapping[str, Any]
    schema: tuple = ()       # the node's parameter schema (types for the parameters file)


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    duration_s: float
    record: bool
    rigs: Mapping[str, RigSettings]   # by namespace: each axis as if its rig carried it alone
    nodes: tuple[NodeLaunch, ...]     # rigs last: they start once their peers are up
    compose: bool = True              # each rig's nodes in one process (a container)
    stages: Mapping[str, tuple[str, ...]] = dataclasses.field(default_factory=dict)
    # the rigs of several axes: rig namespace -> its axes' namespaces
    scans: tuple[str, ...] = ()       # the rig namespaces that publish a scan

    def group_of(self, namespace: str) -> str:
        """The namespace of the rig that carries ``namespace``'s axis (its process group)."""
        for stage, axes in self.stages.items():
            if namespace in axes:
                return stage
        return namespace

    @property
    def groups(self) -> list[str]:
        """One per rig: the namespace of each rig, in the order of the nodes."""
        return list(dict.fromkeys(self.group_of(n.namespace) for n in self.nodes))

    def with_duration(self, duration_s: float) -> "Scenario":
        """The same scenario cut (or stretched) to ``duration_s`` simulated seconds."""
        if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) \
                or not 0 < duration_s < 1e6:
            raise ValueError(f"duration_s: must be a number > 0, got {duration_s!r}")
        nodes = tuple(dataclasses.replace(n, parameters={**n.parameters,
                                                         "duration_s": float(duration_s)})
                      if n.executable == "rig" else n for n in self.nodes)
        rigs = {ns: rig_settings({**r.values, "duration_s": float(duration_s)})
                for ns, r in self.rigs.items()}
        return dataclasses.replace(self, duration_s=float(duration_s), nodes=nodes, rigs=rigs)

    def without_recording(self) -> "Scenario":
        """The same scenario without the recorder (the launcher then names no recorder for
        the rigs to wait for)."""
        return dataclasses.replace(self, record=False)

    def record_topics(self) -> dict[str, str]:
        """Every topic of the graph with its type, fully qualified."""
        topics = {"/clock": "rosgraph_msgs/msg/Clock"}
        for namespace in self.rigs:
            topics.update({f"{namespace}/{t}": ty for t, ty in GRAPH_TOPICS.items()})
        for namespace in self.scans:
            topics[f"{namespace}/scan"] = "nanopos_interfaces/msg/ScanBlock"
        return topics

    def with_readers(self, readers) -> "Scenario":
        """The same scenario with every rig waiting for ``readers`` (fully qualified node
        names) to match the run before block 0."""
        readers = list(dict.fromkeys(readers))
        nodes = tuple(dataclasses.replace(n, parameters={**n.parameters,
                                                         "wait_for_readers": readers or [""]})
                      if n.executable == "rig" else n for n in self.nodes)
        rigs = {ns: rig_settings({**r.values, "wait_for_readers": readers})
                for ns, r in self.rigs.items()}
        return dataclasses.replace(self, nodes=nodes, rigs=rigs)


def _unknown(mapping: Mapping, allowed, path: str):
    if not isinstance(mapping, Mapping):
        raise ValueError(f"{path}: must be a mapping, got {mapping!r}")
    refuse_unknown_keys(path, mapping, allowed)


def _rig_parameters(rig: Mapping, path: str) -> tuple[dict[str, Any], dict[str, str],
                                                     Mapping | None]:
    """The rig parameters of a scenario's ``rig`` section; where the user wrote each (a path
    for error messages, ``[]`` standing for a mode's index); and the ``tuning: {tune_for}``
    spec, applied once the rig's parameters are valid (``_tuning_for_preset``)."""
    _unknown(rig, _RIG_KEYS, path)
    params: dict[str, Any] = {}
    where = {key: f"{path}.daq.{key}" for key in _DAQ_KEYS}
    where.update(plant_preset=f"{path}.plant", reference=f"{path}.reference",
                 events=f"{path}.events", tuning_names=f"{path}.tuning",
                 tuning_values=f"{path}.tuning", duration_s="duration_s", seed="seed",
                 pacing="pacing")
    plant = rig.get("plant", "seed000_x")
    if isinstance(plant, str):
        params["plant_preset"] = plant
    elif isinstance(plant, list):
        params["plant_preset"] = ""
        for i, mode in enumerate(plant, start=1):
            _unknown(mode, {"frequency_hz", "zeta", "sigma"}, f"{path}.plant[{i}]")
        for key in ("frequency_hz", "zeta", "sigma"):
            params[f"mode_{key}"] = [m.get(key) for m in plant]
            where[f"mode_{key}"] = f"{path}.plant[].{key}"
    else:
        raise ValueError(f"{path}.plant: must be a preset name or a list of modes, got {plant!r}")
    for key in ("sample_rate_hz", "block_size", "identification_std_v", "scheme",
                "lockstep_timeout_s"):
        where[key] = f"{path}.{key}"
        if key in rig:
            params[key] = rig[key]
    daq = rig.get("daq", {})
    _unknown(daq, _DAQ_KEYS, f"{path}.daq")
    params.update(daq)
    if "reference" in rig:
        params["reference"] = json.dumps(rig["reference"])
    if "events" in rig:
        params["events"] = json.dumps(rig["events"])
    for section, keys in (("hysteresis", _HYSTERESIS_KEYS), ("creep", _CREEP_KEYS)):
        spec = rig.get(section, {})
        _unknown(spec, keys, f"{path}.{section}")
        for key, parameter in keys.items():
            where[parameter] = f"{path}.{section}.{key}"
            if key in spec:
                params[parameter] = spec[key]
    tuning = rig.get("tuning", {})
    if not isinstance(tuning, Mapping):
        raise ValueError(f"{path}.tuning: must be a mapping of gain names to values, or "
                         "{tune_for: PRESET}")
    if "tune_for" in tuning:
        _unknown(tuning, {"tune_for"}, f"{path}.tuning")
        return params, where, tuning
    if tuning:
        params["tuning_names"] = list(tuning)
        params["tuning_values"] = list(tuning.values())
    return params, where, None


def _common_path(paths: list[str]) -> str:
    """``a.b.c/a.b.d`` as ``a.b.c/d``."""
    parents = {p.rpartition(".")[0] for p in paths}
    if len(paths) > 1 and len(parents) == 1 and "" not in parents:
        return "/".join([paths[0]] + [p.rpartition(".")[2] for p in paths[1:]])
    return "/".join(paths)


def _located(err: ParameterError, where: Mapping[str, str], fallback: str) -> ValueError:
    """``err`` with its parameter replaced by where the scenario says it (``where``: parameter
    key -> scenario path); a parameter the scenario does not set names ``fallback``."""
    if not all(key in where for key in err.keys):
        return ValueError(f"{fallback}: {err}")
    paths = [where[key] for key in err.keys]
    for i, path in enumerate(paths):
        if "[]" in path:   # a mode of the plant list: its index, or the list itself
            paths[i] = (path.replace("[]", f"[{err.index}]") if err.index is not None
                        else path.partition("[]")[0])
        elif i == 0 and err.index is not None:
            paths[i] = f"{path}[{err.index}]"
    return ValueError(err.at(_common_path(paths)))


def _checked_rig(params: Mapping[str, Any], where: Mapping[str, str], path: str) -> RigSettings:
    try:
        return rig_settings(params)
    except ParameterError as err:
        raise _located(err, where, path) from None


def _tuning_for_preset(spec: Mapping, rig: RigSettings, path: str) -> dict:
    """The scheme's tuning rule applied to mode 1 of a preset (a controller pre-tuned for the
    nominal stage, seed 000 Sec. IV-B), for a rig whose parameters are valid. The preset's
    mode is the linear stage's own, not an estimate: no ``sigma_tolerance``."""
    scheme = rig.values["scheme"]
    context = RigContext.from_rig(rig.values)
    try:
        mode = load_plant(spec["tune_for"]).modes[0]
        values = tuning_for(scheme, mode.omega_n_rad_s, mode.zeta, mode.sigma, context)
        # the controller's check of every tuning it sends, on the preset's mode 1
        verdict = check_tuning(scheme, values, mode.omega_n_rad_s, mode.zeta, mode.sigma,
                               context)
    except ValueError as err:
        raise ValueError(f"{path}.tune_for: {err}") from None
    if not verdict.stable:
        raise ValueError(f"{path}.tune_for: the {scheme} tuning for {spec['tune_for']} is "
                         f"refused: {verdict.reason}")
    return dict(zip(get_law(scheme).param_names, (float(v) for v in values)))


def _node_launch(spec: NodeSection, section: str, values, rig: RigSettings,
                 rig_where: Mapping[str, str], namespace: str, path: str) -> NodeLaunch:
    if values is None:
        values = {}
    _unknown(values, {p.name for p in spec.schema}, path)
    values = {k: json.dumps(v) if k == "settings" and isinstance(v, Mapping) else v
              for k, v in values.items()}
    derived = spec.derive(rig)
    params = {**derived, **values}
    # a key of this section is where the user wrote it, else where the rig took it from
    where = {key: rig_where[key] for key in derived if key in rig_where and key not in values}
    where.update({p.name: f"{path}.{p.name}" for p in spec.schema if p.name not in where})
    try:
        spec.validate(params)
    except ParameterError as err:
        raise _located(err, where, path) from None
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None
    return NodeLaunch(spec.package, spec.executable, section, namespace, params, spec.schema)


def scenario_from_mapping(data: Mapping, name: str = "scenario") -> Scenario:
    """Validate a parsed scenario and derive every node's parameters."""
    if not isinstance(data, Mapping) or not data:
        raise ValueError(f"scenario {name}: empty or not a mapping")
    _unknown(data, _TOP_KEYS, "")
    duration_s = data.get("duration_s", 0.3)
    if isinstance(duration_s, bool) or not isinstance(duration_s, (int, float)) \
            or not 0 < duration_s < 1e6:
        raise ValueError(f"duration_s: must be a number > 0, got {duration_s!r}")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed: must be an integer >= 0, got {seed!r}")
    pacing = data.get("pacing", "lockstep")
    if pacing not in PACING_MODES:
        raise ValueError(f"pacing: must be one of {', '.join(PACING_MODES)}, got {pacing!r}")
    record = data.get("record", True)
    if not isinstance(record, bool):
        raise ValueError(f"record: must be true or false, got {record!r}")
    # composed by default, but not in realtime pacing: there one thread cannot carry the rig
    # and its peers' Python work at 1 ms blocks, and composed realtime runs lost blocks to
    # the recorder (docs/performance.md, realtime)
    compose = data.get("compose", pacing != "realtime")
    if not isinstance(compose, bool):
        raise ValueError(f"compose: must be true or false, got {compose!r}")
    axes = data.get("axes")
    if not isinstance(axes, Mapping) or not axes:
        raise ValueError("axes: a scenario needs at least one axis, e.g. axes: {x: {rig: {}}}")
    data, axes = _with_stage_presets(data, axes)
    stage_of = _stages(data.get("stages", {}), axes)
    staged: dict[str, list] = {stage: [] for stage in dict.fromkeys(stage_of.values())}
    rigs: dict[str, RigSettings] = {}
    peers_nodes: list[NodeLaunch] = []
    rig_nodes: list[NodeLaunch] = []
    for index, (axis, sections) in enumerate(axes.items()):
        path = f"axes.{axis}"
        if not isinstance(axis, str) or not axis.isidentifier():
            raise ValueError(f"{path}: axis names must be identifiers (they become namespaces)")
        _unknown(sections, {"rig", *NODE_SECTIONS}, path)
        namespace = f"/{axis}"
        rig_params, where, tune_for = _rig_parameters(sections.get("rig", {}), f"{path}.rig")
        present = [(section, spec) for section, spec in NODE_SECTIONS.items()
                   if section in sections]
        rig_params.update(duration_s=float(duration_s), seed=seed + index, pacing=pacing,
                          lockstep_peers=[spec.peer for _, spec in present] or [""])
        # the rig's own parameters first: every later step may rely on them
        rig = _checked_rig(rig_params, where, f"{path}.rig")
        if tune_for is not None:
            tuning = _tuning_for_preset(tune_for, rig, f"{path}.rig.tuning")
            rig_params.update(tuning_names=list(tuning), tuning_values=list(tuning.values()))
            rig = _checked_rig(rig_params, where, f"{path}.rig")
        rigs[namespace] = rig
        tracker_lambda_min = None   # the axis's VFF-RLS lambda_min, if its estimator has one
        for section, spec in present:
            values = dict(sections[section] or {})
            if section == "supervisor":
                values.setdefault("wait_for_estimate", "estimator" in sections)
                if tracker_lambda_min is not None:   # Algorithm 1 has one lambda_min
                    values.setdefault("lambda_min", tracker_lambda_min)
            launched = _node_launch(spec, section, values, rig, where, namespace,
                                    f"{path}.{section}")
            peers_nodes.append(launched)
            if section == "estimator":
                method, settings = estimator_settings(launched.parameters)
                if identification_by_forgetting_factor(method):
                    tracker_lambda_min = vff_settings(
                        method, 1.0 / launched.parameters["sample_rate_hz"],
                        **settings).min_forgetting_factor
            if section == "supervisor" and tracker_lambda_min is not None:
                try:
                    check_identification_threshold(launched.parameters["lambda_min"],
                                                   tracker_lambda_min)
                except ValueError as err:
                    raise ValueError(f"{path}.supervisor: {err}") from None
        if axis in stage_of:
            staged[stage_of[axis]].append((axis, rig_params, where))
        else:
            rig_nodes.append(NodeLaunch("nanopos_rig", "rig", "rig", namespace, rig_params,
                                        RIG_PARAMETERS))
    stages, scans = {}, []
    for stage, members in staged.items():
        launched = _stage_launch(stage, members, data["stages"][stage], rigs)
        rig_nodes.append(launched)
        stages[launched.namespace] = tuple(f"/{axis}" for axis, _, _ in members)
        if launched.parameters["grating"] != "{}":
            scans.append(launched.namespace)
    return Scenario(name, str(data.get("description", "")), float(duration_s), record, rigs,
                    tuple(peers_nodes + rig_nodes), compose, stages, tuple(scans))


def _with_stage_presets(data: Mapping, axes: Mapping):
    """``data`` and its ``axes`` with each stage's ``preset`` (``config/stages``) merged in:
    the preset's per-axis rig keys and couplings are defaults; what the scenario writes wins.
    The preset's axes are the stage's in order (its first axis is the stage's first)."""
    stages = data.get("stages", {})
    if not isinstance(stages, Mapping) or not any(
            isinstance(s, Mapping) and "preset" in s for s in stages.values()):
        return data, axes
    axes = {name: dict(sections or {}) for name, sections in axes.items()}
    stages = {name: dict(section) for name, section in stages.items()}
    for stage, section in stages.items():
        if "preset" not in section:
            continue
        path = f"stages.{stage}.preset"
        file = config_dir() / "stages" / f"{section['preset']}.yaml"
        if not isinstance(section["preset"], str) or not file.is_file():
            known = sorted(p.stem for p in (config_dir() / "stages").glob("*.yaml"))
            raise ValueError(f"{path}: no stage preset {section['preset']!r} "
                             f"(known: {', '.join(known)})")
        preset = yaml.safe_load(file.read_text()) or {}
        _unknown(preset, _PRESET_KEYS, f"{file.name}")
        preset_axes = dict(preset.get("axes") or {})
        members = section.get("axes")
        if not isinstance(members, list) or len(members) != len(preset_axes):
            raise ValueError(f"{path}: preset {section['preset']} has {len(preset_axes)} axes "
                             f"({', '.join(preset_axes)}); stages.{stage}.axes must name as "
                             f"many, got {members!r}")
        named = dict(zip(preset_axes, members))
        for axis, rig in preset_axes.items():
            _unknown(rig, _PRESET_RIG_KEYS, f"{file.name}.axes.{axis}")
            if named[axis] in axes:
                axes[named[axis]]["rig"] = _merged(rig, axes[named[axis]].get("rig") or {})
        section.setdefault("couplings", [
            {**c, "from": named.get(c.get("from"), c.get("from")),
             "to": named.get(c.get("to"), c.get("to"))} for c in preset.get("couplings", [])])
        del section["preset"]
    return {**data, "axes": axes, "stages": stages}, axes


def _merged(preset: Mapping, written: Mapping) -> dict:
    """A rig section from a preset's defaults and what the scenario writes; the sections that
    are mappings (``daq``, ``hysteresis``, ``creep``) merge key by key."""
    out = dict(preset)
    for key, value in written.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = {**out[key], **value}
        else:
            out[key] = value
    return out


def _stages(spec, axes: Mapping) -> dict[str, str]:
    """Which stage carries each axis that one is named for (axis -> stage)."""
    if not isinstance(spec, Mapping):
        raise ValueError(f"stages: must be a mapping of stage names, got {spec!r}")
    stage_of: dict[str, str] = {}
    for stage, section in spec.items():
        path = f"stages.{stage}"
        if not isinstance(stage, str) or not stage.isidentifier() or stage in axes:
            raise ValueError(f"{path}: a stage's name must be an identifier and not an axis's "
                             "(it becomes the rig's namespace)")
        _unknown(section, _STAGE_KEYS, path)
        members = section.get("axes")
        if not isinstance(members, list) or len(members) < 2:
            raise ValueError(f"{path}.axes: a stage carries two axes or more, got {members!r}")
        for member in members:
            if member not in axes:
                raise ValueError(f"{path}.axes: {member!r} is not an axis of axes "
                                 f"({', '.join(axes)})")
            if member in stage_of:
                raise ValueError(f"{path}.axes: {member!r} is carried by stage "
                                 f"{stage_of[member]} already")
            stage_of[member] = stage
    return stage_of


_STAGE_NAMES = {p.name for p in STAGE_PARAMETERS}
_AXIS_NAMES = {p.name for p in AXIS_PARAMETERS}


def _stage_launch(stage: str, members, section: Mapping, rigs: Mapping) -> NodeLaunch:
    """The rig of a stage: its axes' parameters prefixed, the stage's from its first axis (they
    must agree: one sample loop has one rate and one block size), its couplings and grating."""
    path = f"stages.{stage}"
    first_axis, first, _ = members[0]
    params: dict[str, Any] = {k: v for k, v in rigs[f"/{first_axis}"].values.items()
                              if k in _STAGE_NAMES and k not in _STAGE_KEYS}
    where: dict[str, str] = {}
    for axis, values, axis_where in members:
        for key in ("sample_rate_hz", "block_size", "lockstep_timeout_s"):
            mine, theirs = (rigs[f"/{a}"].values[key] for a in (axis, first_axis))
            if mine != theirs:
                raise ValueError(f"{path}: axes {first_axis} and {axis} differ in {key} "
                                 f"({theirs!r} and {mine!r}); a stage's axes share one sample "
                                 "loop")
        for key, value in values.items():
            if key in _AXIS_NAMES:
                params[f"{axis}.{key}"] = value
        where.update({f"{axis}.{k}": w for k, w in axis_where.items() if k in _AXIS_NAMES})
        where.update({k: w for k, w in axis_where.items() if k in _STAGE_NAMES})
    params["axes"] = [axis for axis, _, _ in members]
    params["couplings"] = json.dumps(section.get("couplings", []))
    params["grating"] = json.dumps(section.get("grating", {}))
    where.update(axes=f"{path}.axes", couplings=f"{path}.couplings", grating=f"{path}.grating")
    try:
        stage_settings(params)
    except ParameterError as err:
        raise _located(err, where, path) from None
    return NodeLaunch("nanopos_rig", "rig", "rig", f"/{stage}", params,
                      rig_schema(params["axes"]))


def load_scenario(path_or_name: str | pathlib.Path) -> Scenario:
    """A scenario from a YAML path, or a name in ``config/scenarios``."""
    path = pathlib.Path(path_or_name)
    if not path.suffix:
        path = config_dir() / "scenarios" / f"{path_or_name}.yaml"
    if not path.is_file():
        raise ValueError(f"scenario {path_or_name!s}: no such file {path}")
    text = path.read_text()
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ValueError(f"scenario {path.name}: invalid YAML{where}: "
                         f"{getattr(err, 'problem', err)}") from None
    return scenario_from_mapping(data, path.stem)
