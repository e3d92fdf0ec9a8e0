"""The node parameters a run folder holds (``RUN/params/*.yaml``, written by the launcher) and
the scenario of ``config/scenarios`` they are: what ``nanopos report`` states of a run besides
its recording.

Two runs' parameters are the same scenario when every node's parameters are equal apart from
``duration_s`` (``--duration`` overrides it); numbers compare as floats and JSON values (the
rig's reference and events) parsed (docs/report.md).
"""
from __future__ import annotations

import json
import pathlib

import yaml

from nanopos_common.paths import config_dir

from .scenario import Scenario, load_scenario

__all__ = ["read_run_parameters", "matching_scenario", "initial_tuning"]


def read_run_parameters(run_dir: pathlib.Path) -> tuple[dict, dict]:
    """``RUN/params/*.yaml``: the texts by file name and the parameters by node name."""
    texts, params = {}, {}
    folder = run_dir / "params"
    for path in sorted(folder.glob("*.yaml")) if folder.is_dir() else []:
        texts[path.name] = path.read_text()
        try:
            data = yaml.safe_load(texts[path.name])
        except yaml.YAMLError:
            continue
        for node, body in (data.items() if isinstance(data, dict) else []):
            if isinstance(body, dict) and isinstance(body.get("ros__parameters"), dict):
                params[node] = body["ros__parameters"]
    return texts, params


def _normalised(value):
    """Numbers as floats, JSON text (the rig's reference and events) parsed."""
    if isinstance(value, str) and value[:1] in ("{", "["):
        try:
            return _normalised(json.loads(value))
        except json.JSONDecodeError:
            return value
    if isinstance(value, dict):
        return {k: _normalised(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_normalised(v) for v in value]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    return value


def _same_parameters(expected: dict, found: dict) -> bool:
    """Equal apart from ``duration_s`` (``--duration`` overrides it)."""
    keys = (set(expected) | set(found)) - {"duration_s"}
    return all(_normalised(expected.get(k)) == _normalised(found.get(k)) for k in keys)


def matching_scenario(params: dict) -> Scenario | None:
    """The scenario of ``config/scenarios`` whose node parameters are the run's."""
    nodes = {k: v for k, v in params.items() if k != "/recorder"}
    try:
        files = sorted((config_dir() / "scenarios").glob("*.yaml"))
    except FileNotFoundError:
        return None
    for path in files:
        try:
            scenario = load_scenario(path)
        except ValueError:
            continue
        expected = {f"{n.namespace}/{n.name}": n.parameters for n in scenario.nodes}
        if expected.keys() == nodes.keys() and all(
                _same_parameters(expected[k], nodes[k]) for k in nodes):
            return scenario
    return None


def rig_parameters(params: dict, namespace: str) -> dict:
    """The parameters of the rig carrying the axis ``namespace``, as a one-axis rig names them:
    its own rig's, or a stage rig's whose ``axes`` name it (``AXIS.`` prefixes stripped, the
    stage's parameters kept)."""
    if f"{namespace}/rig" in params:
        return params[f"{namespace}/rig"]
    axis = namespace.strip("/")
    for node, values in params.items():
        if node.endswith("/rig") and axis in (values.get("axes") or []):
            own = {k[len(axis) + 1:]: v for k, v in values.items() if k.startswith(f"{axis}.")}
            stage = {k: v for k, v in values.items()
                     if "." not in k and k not in ("axes", "couplings", "grating")}
            return {**stage, **own}
    return {}


def initial_tuning(params: dict, namespace: str) -> dict:
    """The rig's initial tuning of an axis (``tuning_names``/``tuning_values``), by name."""
    rig = rig_parameters(params, namespace)
    names, values = rig.get("tuning_names") or [], rig.get("tuning_values") or []
    return {n: float(v) for n, v in zip(names, values) if isinstance(v, (int, float))}
