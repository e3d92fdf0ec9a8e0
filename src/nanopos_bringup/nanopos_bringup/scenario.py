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
"""
from __future__ import annotations

import dataclasses
import json
import pathlib
from typing import Any, Callable, Mapping

import yaml

from nanopos_common.checks import ParameterError
from nanopos_common.estimation_methods import identification_by_forgetting_factor
from nanopos_common.paths import config_dir
from nanopos_controller.controller_settings import CONTROLLER_PARAMETERS, controller_settings
from nanopos_controller.laws import get_law
from nanopos_controller.poedm import check_identification_threshold
from nanopos_controller.retune import RigContext, tuning_rule
from nanopos_controller.supervisor_settings import SUPERVISOR_PARAMETERS, supervisor_settings
from nanopos_estimator.estimator_settings import ESTIMATOR_PARAMETERS, estimator_settings
from nanopos_estimator.rls import make_settings as vff_settings
from nanopos_plant.presets import load_plant
from nanopos_rig.rig_settings import PACING_MODES, RIG_PARAMETERS, RigSettings, rig_settings

__all__ = ["NodeLaunch", "Scenario", "load_scenario", "scenario_from_mapping", "GRAPH_TOPICS"]

_TOP_KEYS = {"description", "duration_s", "seed", "pacing", "record", "compose", "axes"}
_RIG_KEYS = {"plant", "sample_rate_hz", "block_size", "daq", "reference", "events",
             "identification_std_v", "scheme", "tuning", "lockstep_timeout_s"}
_DAQ_KEYS = {"dac_bits", "dac_min_v", "dac_max_v", "adc_bits", "adc_min_v", "adc_max_v",
             "amplifier_gain", "amplifier_limit_v", "sensor_gain_v_per_unit",
             "sensor_noise_std_v", "reconstruction_cutoff_hz", "anti_aliasing_cutoff_hz"}


@dataclasses.dataclass(frozen=True)
class NodeSection:
    """An axis section besides ``rig``: the node it starts and how its parameters are made.

    ``derive`` takes the rig's parameters and returns the ones this node takes from the rig
    (sample rate, DAC range, filters), so that a scenario says them once.
    """

    package: str
    executable: str
    peer: str                 # the rig's lockstep peer name
    schema: tuple
    validate: Callable[[Mapping[str, Any]], Any]
    derive: Callable[[Mapping[str, Any]], dict]


_RIG_CONTEXT_KEYS = ("sample_rate_hz", "dac_min_v", "dac_max_v", "reconstruction_cutoff_hz",
                     "anti_aliasing_cutoff_hz")   # what RigContext.from_rig reads of a rig


def _controller_from_rig(rig: Mapping[str, Any]) -> dict:
    return {key: rig[key] for key in _RIG_CONTEXT_KEYS}


def _estimator_from_rig(rig: Mapping[str, Any]) -> dict:
    return {"sample_rate_hz": rig["sample_rate_hz"]}


def _supervisor_from_rig(rig: Mapping[str, Any]) -> dict:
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
    rigs: Mapping[str, RigSettings]   # by namespace
    nodes: tuple[NodeLaunch, ...]     # rigs last: they start once their peers are up
    compose: bool = True              # each axis's nodes in one process (a container)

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
    extra = sorted(set(mapping) - set(allowed))
    if extra:
        where = f"{path}.{extra[0]}" if path else extra[0]
        raise ValueError(f"{where}: unknown key (allowed: {', '.join(sorted(allowed))})")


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
    nominal stage, seed 000 Sec. IV-B), for a rig whose parameters are valid."""
    scheme = rig.values["scheme"]
    try:
        rule = tuning_rule(scheme)
        mode = load_plant(spec["tune_for"]).modes[0]
        values = rule(mode.omega_n_rad_s, mode.zeta, mode.sigma, RigContext.from_rig(rig.values))
    except ValueError as err:
        raise ValueError(f"{path}.tune_for: {err}") from None
    return dict(zip(get_law(scheme).param_names, (float(v) for v in values)))


def _node_launch(spec: NodeSection, section: str, values, rig: RigSettings,
                 rig_where: Mapping[str, str], namespace: str, path: str) -> NodeLaunch:
    if values is None:
        values = {}
    _unknown(values, {p.name for p in spec.schema}, path)
    values = {k: json.dumps(v) if k == "settings" and isinstance(v, Mapping) else v
              for k, v in values.items()}
    derived = spec.derive(rig.values)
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
        rig_nodes.append(NodeLaunch("nanopos_rig", "rig", "rig", namespace, rig_params,
                                    RIG_PARAMETERS))
    return Scenario(name, str(data.get("description", "")), float(duration_s), record, rigs,
                    tuple(peers_nodes + rig_nodes), compose)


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
