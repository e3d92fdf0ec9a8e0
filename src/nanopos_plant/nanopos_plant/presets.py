"""Named stage presets, kept as YAML under ``config/plants/`` (frequencies in Hz at this edge)."""
from __future__ import annotations

import math
import pathlib
from typing import Mapping

import yaml

from nanopos_common.checks import positive, refuse_unknown_keys
from nanopos_common.paths import config_dir

from .modal import ModalPlant, Mode

__all__ = ["load_plant", "plant_from_spec", "preset_names"]


def preset_names() -> list[str]:
    return sorted(p.stem for p in (config_dir() / "plants").glob("*.yaml"))


def plant_from_spec(modes) -> ModalPlant:
    """A plant from a list of ``{frequency_hz, zeta, sigma}`` mappings (mode 1 first)."""
    if not isinstance(modes, list) or not modes:
        raise ValueError(f"modes must be a non-empty list, got {modes!r}")
    result = []
    for i, spec in enumerate(modes, start=1):
        if not isinstance(spec, Mapping):
            raise ValueError(f"modes[{i}] must be a mapping, got {spec!r}")
        refuse_unknown_keys(f"modes[{i}]", spec, ("frequency_hz", "zeta", "sigma"))
        missing = [k for k in ("frequency_hz", "zeta", "sigma") if k not in spec]
        if missing:
            raise ValueError(f"modes[{i}].{missing[0]} is required")
        frequency_hz = positive(f"modes[{i}].frequency_hz", spec["frequency_hz"])
        try:
            result.append(Mode(2 * math.pi * frequency_hz, spec["zeta"], spec["sigma"]))
        except ValueError as err:
            raise ValueError(f"modes[{i}]: {err}") from None
    return ModalPlant(tuple(result))


def load_plant(name: str) -> ModalPlant:
    """A preset by name (``seed000_x``, ``seed000_y``, ``seed003_stage``) or a YAML path."""
    path = pathlib.Path(name)
    if not path.suffix:
        path = config_dir() / "plants" / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"plant preset {name!r} not found (known: {', '.join(preset_names())})")
    data = yaml.safe_load(path.read_text()) or {}
    return plant_from_spec(data.get("modes"))
