"""Open loop with a static feed-forward: ``u = k_ff * r`` (the rig's default law)."""
from __future__ import annotations

import numpy as np

from nanopos_common.jit import jit

__all__ = ["PARAM_NAMES", "STATE_SIZE", "step", "default_params"]

PARAM_NAMES = ("k_ff",)
STATE_SIZE = 0


def default_params() -> np.ndarray:
    return np.array([1.0])


@jit
def step(params, state, r, y):
    return params[0] * r
