"""What the controller knows of the rig it tunes: ``RigContext``, the one place it is derived
from the rig's parameters (``RigContext.from_rig``), and the stability check's default
margin."""
from __future__ import annotations

import dataclasses
from typing import Any, Mapping

from nanopos_common.schema import DEFAULT_SAMPLE_RATE_HZ

__all__ = ["RigContext", "DEFAULT_MIN_MODULUS_MARGIN"]

DEFAULT_MIN_MODULUS_MARGIN = 0.1
"""The smallest distance of the loop's Nyquist curve from -1 a tuning may have
(``stability.check_closed_loop``)."""


@dataclasses.dataclass(frozen=True)
class RigContext:
    """What a tuning rule and the stability check need to know of the rig.

    Cut-offs of 0 mean no filter. ``beta_k_v`` is ``β_K`` of seed 003, eq. (5), for the
    ``pi2`` rule (2 V, the value of ``scripts/reproduce_seed003_windup.py``).
    ``sigma_tolerance``: the relative error of an estimate's ``sigma`` allowed for: the rule
    designs for ``sigma (1 + t)`` (``retune.tuning_for``) and the check closes the loop with
    ``sigma`` scaled by ``1 - t``, 1 and ``1 + t`` (a piezo stage's hysteresis lowers the
    small-signal gain a linear estimator sees: docs/stage_nonlinear.md).
    """

    sample_time_s: float = 1.0 / DEFAULT_SAMPLE_RATE_HZ
    dac_min_v: float = -10.0
    dac_max_v: float = 10.0
    reconstruction_cutoff_hz: float = 0.0
    anti_aliasing_cutoff_hz: float = 0.0
    min_modulus_margin: float = DEFAULT_MIN_MODULUS_MARGIN
    beta_k_v: float = 2.0
    sigma_tolerance: float = 0.0

    @classmethod
    def from_rig(cls, values: Mapping[str, Any]) -> "RigContext":
        """The context of a rig from parameters named as the rig's (``sample_rate_hz``,
        ``dac_min_v``, ``dac_max_v``, ``reconstruction_cutoff_hz``, ``anti_aliasing_cutoff_hz``)
        and, when present, the controller's ``min_modulus_margin``, ``beta_k_v`` and
        ``sigma_tolerance``; a missing
        key takes the default above. The one place these are derived from parameters."""
        default = cls()
        return cls(**{field.name: float(values.get(field.name, getattr(default, field.name)))
                      for field in dataclasses.fields(cls) if field.name != "sample_time_s"},
                   sample_time_s=1.0 / float(values.get("sample_rate_hz",
                                                        DEFAULT_SAMPLE_RATE_HZ)))
