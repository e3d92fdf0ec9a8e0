"""Open loop with a static feed-forward: ``u = k_ff * r`` (the rig's default law).

The smallest law of the contract (``docs/laws.md``, where it is the worked example): no state,
no feedback, so its linear model has no state and it has no tuning rule.
"""
from __future__ import annotations

import numpy as np

from nanopos_common.jit import jit

from .contract import ControlLaw

__all__ = ["LAW", "PARAM_NAMES", "STATE_SIZE", "step", "default_params", "linear_model"]

PARAM_NAMES = ("k_ff",)
STATE_SIZE = 0


def default_params() -> np.ndarray:
    """``u = r``."""
    return np.array([1.0])


@jit
def step(params, state, r, y):
    """``u_k = k_ff r_k``."""
    return params[0] * r


def linear_model(params: np.ndarray, sample_time_s: float):
    """``u = k_ff r``: no state, no feedback."""
    return np.zeros((0, 0)), np.zeros((0, 2)), np.zeros(0), np.array([float(params[0]), 0.0])


LAW = ControlLaw(name="open_loop", law_id=0, param_names=PARAM_NAMES, param_units=("V/V",),
                 state_size=STATE_SIZE, default_params=default_params, step=step,
                 linear_model=linear_model)
