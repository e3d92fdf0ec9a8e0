"""The rig's interface to the control laws: one compiled dispatch and a registry.

A law is a pair of float64 arrays, ``params`` (the tuning, swapped atomically at block
boundaries) and ``state`` (integrators and filter memories, carried over), and a compiled
``step(params, state, r, y) -> u`` that the rig's sample loop calls once per sample with the
reference and the ADC reading. ``control_step`` dispatches on the law's integer id so that the
loop compiles once for every law.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from nanopos_common.jit import jit

from . import conditional_pi2, irc, notch, open_loop, ppf

__all__ = ["ControlLaw", "LAWS", "get_law", "control_step"]

OPEN_LOOP_ID = 0
IRC_ID = 1
NOTCH_ID = 2  # seed 001: PI + fixed notch
ANF_ID = 3    # seed 001: PI + adaptive notch (the same kernel, centre set from the estimate)
PPF_ID = 4    # seed 001: PI + positive position feedback
PI2_ID = 5


@jit
def control_step(law_id, params, state, r, y):
    """``u`` for one sample of law ``law_id``."""
    if law_id == OPEN_LOOP_ID:
        return open_loop.step(params, state, r, y)
    if law_id == IRC_ID:
        return irc.step(params, state, r, y)
    if law_id == NOTCH_ID or law_id == ANF_ID:
        return notch.step(params, state, r, y)
    if law_id == PPF_ID:
        return ppf.step(params, state, r, y)
    if law_id == PI2_ID:
        return conditional_pi2.step(params, state, r, y)
    return np.nan


def _keep_state(old_params, new_params, state):
    return state


@dataclasses.dataclass(frozen=True)
class ControlLaw:
    """What the rig needs to know of a law to run and retune it.

    ``bumpless`` maps ``(old_params, new_params, state)`` to the state the new tuning starts
    from so that ``u`` does not jump at the swap.
    """

    name: str
    law_id: int
    param_names: tuple[str, ...]
    state_size: int
    default_params: Callable[[], np.ndarray]
    bumpless: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] = _keep_state

    def params_from(self, names, values) -> np.ndarray:
        """Order a tuning's ``names``/``values`` as this law's parameter vector."""
        given = dict(zip(names, values))
        missing = [n for n in self.param_names if n not in given]
        extra = sorted(set(given) - set(self.param_names))
        if missing or extra:
            raise ValueError(f"tuning for {self.name}: missing {missing}, unknown {extra}")
        params = np.array([float(given[n]) for n in self.param_names])
        if not np.all(np.isfinite(params)):
            raise ValueError(f"tuning for {self.name}: non-finite gain in {dict(given)}")
        return params


LAWS = {
    "open_loop": ControlLaw("open_loop", OPEN_LOOP_ID, open_loop.PARAM_NAMES,
                            open_loop.STATE_SIZE, open_loop.default_params),
    "irc": ControlLaw("irc", IRC_ID, irc.PARAM_NAMES, irc.STATE_SIZE, irc.default_params,
                      irc.bumpless),
    "notch": ControlLaw("notch", NOTCH_ID, notch.PARAM_NAMES, notch.STATE_SIZE,
                        notch.default_params, notch.bumpless),
    "anf": ControlLaw("anf", ANF_ID, notch.PARAM_NAMES, notch.STATE_SIZE, notch.default_params,
                      notch.bumpless),
    "ppf": ControlLaw("ppf", PPF_ID, ppf.PARAM_NAMES, ppf.STATE_SIZE, ppf.default_params,
                      ppf.bumpless),
    "pi2": ControlLaw("pi2", PI2_ID, conditional_pi2.PARAM_NAMES, conditional_pi2.STATE_SIZE,
                      conditional_pi2.default_params, conditional_pi2.bumpless),
}


def get_law(name: str) -> ControlLaw:
    try:
        return LAWS[name]
    except KeyError:
        raise ValueError(f"scheme must be one of {sorted(LAWS)}, got {name!r}") from None
