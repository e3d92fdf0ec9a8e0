"""The registry of the control laws: ``LAWS``, ``get_law`` and the compiled ``control_step``.

Each law module exports one record (``contract.ControlLaw``: name, id, parameters and units,
state size, default tuning, compiled ``step``, ``bumpless``, ``linear_model``, ``tuning_rule``);
the registry is the tuple of those records, one line per law. Everything else is derived from
it: the rig's dispatch here, ``stability.CONTROLLER_MODELS``, ``retune.RULES`` and
``retune.FIXED_SCHEMES``, and the units of :func:`gain_units`. Adding a law is one new module
and one line in :data:`_RECORDS` (``docs/laws.md``).

``control_step(law_id, params, state, r, y)`` is compiled (numba, cached on disk): the rig's
sample loop calls it once per sample, so that the loop compiles once for every law. It is an
``if law_id == k`` chain over a fixed number of slots (``_SLOTS``, 8), each slot the ``step`` of
the law with that id, filled from the records; an id no law has gives NaN. A ninth law needs a
ninth slot (one more ``_STEP_8`` line and branch). A chain unrolled from the records at compile
time (numba ``overload``) would need no slots, but it either compiles far slower (its links
inlined) or runs the loop slower (not inlined) than these plain calls, which LLVM inlines
(measured: ``docs/performance.md``).
"""
from __future__ import annotations

import numpy as np

from nanopos_common.jit import jit

from . import irc, notch, open_loop, pi2_law, ppf
from .contract import ControlLaw

__all__ = ["ControlLaw", "LAWS", "get_law", "control_step", "gain_units"]

_RECORDS: tuple[ControlLaw, ...] = (
    open_loop.LAW,     # 0
    irc.LAW,           # 1: seed 000, IRC with integral tracking
    notch.NOTCH_LAW,   # 2: seed 001, PI + fixed notch
    notch.ANF_LAW,     # 3: seed 001, PI + adaptive notch (the notch kernel, centre retuned)
    ppf.LAW,           # 4: seed 001, PI + positive position feedback
    pi2_law.LAW,       # 5: seed 003, conditional-integrator PI² with feed-forward
)
"""Every law, once. Names and ids are fixed for good: the recordings carry them."""


def _registry(records: tuple[ControlLaw, ...]) -> dict[str, ControlLaw]:
    names = [law.name for law in records]
    ids = [law.law_id for law in records]
    if len(set(names)) != len(names) or len(set(ids)) != len(ids):
        raise ValueError(f"law names and ids must be unique, got {list(zip(names, ids))}")
    return {law.name: law for law in records}


LAWS: dict[str, ControlLaw] = _registry(_RECORDS)
"""Scheme name -> its record."""


def get_law(name: str) -> ControlLaw:
    """The record of scheme ``name``; ``ValueError`` naming the known ones otherwise."""
    try:
        return LAWS[name]
    except KeyError:
        raise ValueError(f"scheme must be one of {sorted(LAWS)}, got {name!r}") from None


def gain_units(scheme: str | None = None) -> dict[str, str]:
    """Parameter name -> unit for ``scheme``, or for every law's parameters (``None``); a name
    that several laws share has the same unit in each (``tests/controller/test_laws.py``)."""
    if scheme is not None:
        return get_law(scheme).units
    units: dict[str, str] = {}
    for law in _RECORDS:
        units.update(law.units)
    return units


@jit
def _no_law(params, state, r, y):
    """The step of an id no law has: NaN."""
    return np.nan


_SLOTS = 8
"""Law ids the dispatch has room for (0 to 7); raise it, and add a line below, for a ninth."""


def _steps_by_id(records: tuple[ControlLaw, ...]) -> list:
    """Each slot's ``step``: the law with that id, or :func:`_no_law`."""
    steps = [_no_law] * _SLOTS
    for law in records:
        if not 0 <= law.law_id < _SLOTS:
            raise ValueError(f"law {law.name}: id {law.law_id} outside 0..{_SLOTS - 1}")
        steps[law.law_id] = law.step
    return steps


(_STEP_0, _STEP_1, _STEP_2, _STEP_3, _STEP_4, _STEP_5, _STEP_6,
 _STEP_7) = _steps_by_id(_RECORDS)


@jit
def control_step(law_id, params, state, r, y):
    """``u`` for one sample of law ``law_id`` (NaN for an unknown id)."""
    if law_id == 0:
        return _STEP_0(params, state, r, y)
    if law_id == 1:
        return _STEP_1(params, state, r, y)
    if law_id == 2:
        return _STEP_2(params, state, r, y)
    if law_id == 3:
        return _STEP_3(params, state, r, y)
    if law_id == 4:
        return _STEP_4(params, state, r, y)
    if law_id == 5:
        return _STEP_5(params, state, r, y)
    if law_id == 6:
        return _STEP_6(params, state, r, y)
    if law_id == 7:
        return _STEP_7(params, state, r, y)
    return np.nan
