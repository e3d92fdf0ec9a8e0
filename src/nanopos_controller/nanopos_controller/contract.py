"""The law contract: the one record (:class:`ControlLaw`) each law module exports.

A law is a pair of float64 arrays, ``params`` (the tuning, swapped atomically at block
boundaries) and ``state`` (integrators and filter memories, carried over), and a compiled
``step(params, state, r, y) -> u`` that the rig's sample loop calls once per sample with the
reference and the ADC reading. Its record says everything else the project needs of it: the
parameters and their units, the default tuning, the bumpless hand-over, the linear model the
stability check closes around the stage, and the tuning rule the controller retunes it with.
``laws.py`` registers the records; ``docs/laws.md`` describes the contract and how to add a law.
"""
from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

if TYPE_CHECKING:
    from .rig_context import RigContext

__all__ = ["ControlLaw", "LinearModel", "TuningRule", "keep_state", "resume_as_set_aside"]

LinearModel = Callable[[np.ndarray, float],
                       tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]
"""``(params, sample_time_s) -> (A, B, C, D)``: the unsaturated law as a discrete state space
with inputs ``[r_k, y_k]``, ``x_{k+1} = A x_k + B [r_k, y_k]``, ``u_k = C x_k + D [r_k, y_k]``;
``ValueError`` with a reason when the tuning cannot run at that sample time."""

TuningRule = Callable[[float, float, float, "RigContext"], np.ndarray]
"""``(omega_n_rad_s, zeta, sigma, rig) -> params``: a tuning for the one-mode stage of seed 000,
eq. 1, on the rig ``rig`` (``rig_context.RigContext``); ``ValueError`` when there is none."""


def keep_state(old_params: np.ndarray, new_params: np.ndarray,
               state: np.ndarray) -> np.ndarray:
    """The hand-over of a law whose state needs no adjusting at a swap: the state as it is."""
    return state


def resume_as_set_aside(params: np.ndarray, state: np.ndarray, drive_v: float) -> np.ndarray:
    """The resumption of a law with no bumpless one: its state as it was set aside."""
    return state


@dataclasses.dataclass(frozen=True)
class ControlLaw:
    """Everything the project knows of one control law.

    Attributes
    ----------
    name, law_id
        The scheme name and the integer id the compiled dispatch and the recordings carry;
        both are fixed for good once a recording holds them.
    param_names, param_units
        The tuning vector's entries in order and the unit of each (for plots and docs; ``1``
        for a ratio, ``0/1`` for a flag).
    state_size
        Length of the state vector; the zero state is the law at rest.
    default_params
        ``() -> params``: the tuning a rig starts with when it is given none.
    step
        The compiled ``step(params, state, r, y) -> u``; it updates ``state`` in place.
    linear_model
        The unsaturated ``step`` as a discrete state space (:data:`LinearModel`).
    tuning_rule
        The rule the controller retunes the law with (:data:`TuningRule`); ``None`` for a law
        that is never tuned from an estimate.
    bumpless
        ``(old_params, new_params, state) -> state``: the state the new tuning starts from so
        that ``u`` does not jump at the swap; it must not modify ``state``.
    fixed_reason
        Non-empty for a law whose rule gives an initial tuning only: why ``retune.decide``
        refuses to retune it.
    resume
        ``(params, state, drive_v) -> state``: the state the law starts from when the loop
        closes again after open-loop identification (seed 001, POEDM), the drive having been
        ``drive_v`` (the reference, without the identification noise) and ``state`` the one
        set aside when identification began; it must not modify ``state``. A law that
        resumes bumplessly starts at that drive with no error history; the default resumes
        as set aside.
    """

    name: str
    law_id: int
    param_names: tuple[str, ...]
    param_units: tuple[str, ...]
    state_size: int
    default_params: Callable[[], np.ndarray]
    step: Any
    linear_model: LinearModel
    tuning_rule: TuningRule | None = None
    bumpless: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray] = keep_state
    fixed_reason: str = ""
    resume: Callable[[np.ndarray, np.ndarray, float], np.ndarray] = resume_as_set_aside

    def __post_init__(self):
        if len(self.param_units) != len(self.param_names):
            raise ValueError(f"law {self.name}: {len(self.param_names)} parameters but "
                             f"{len(self.param_units)} units")

    @property
    def units(self) -> dict[str, str]:
        """Parameter name -> unit."""
        return dict(zip(self.param_names, self.param_units))

    def params_from(self, names, values) -> np.ndarray:
        """Order a tuning's ``names``/``values`` as this law's parameter vector; a
        ``ValueError`` unless they pair one to one, each of this law's names once."""
        names, values = list(names), list(values)
        if len(names) != len(values) or len(set(names)) != len(names):
            raise ValueError(f"tuning for {self.name}: needs each of {list(self.param_names)} "
                             f"once with one value each, got names {names} and "
                             f"{len(values)} values")
        given = dict(zip(names, values))
        missing = [n for n in self.param_names if n not in given]
        extra = sorted(set(given) - set(self.param_names))
        if missing or extra:
            raise ValueError(f"tuning for {self.name}: missing {missing}, unknown {extra}")
        params = np.array([float(given[n]) for n in self.param_names])
        if not np.all(np.isfinite(params)):
            raise ValueError(f"tuning for {self.name}: non-finite gain in {dict(given)}")
        return params
