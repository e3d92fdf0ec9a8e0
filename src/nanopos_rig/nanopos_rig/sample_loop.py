"""The rig's sample loop: stage, DAQ chain and control law stepped sample by sample.

The linear chain from the DAC output to the ADC input is discretised exactly
(``nanopos_plant.chain``). The nonlinear parts (converter clipping
and quantisation, the amplifier limit) and the control law run per sample inside one compiled
function (numba), so a block never waits on Python or ROS. Per sample ``k``::

    y_k = ADC(C x_k + D_n n_k)
    u_k = DAC(law(r_k + r2_k, y_k))   (clipped to the amplifier's input limit too)
    x_{k+1} = A_d x_k + B_u u_k + B_n n_k

with ``n`` the sensor noise and ``r2`` the Gaussian identification noise (zero unless asked for).
Tunings, law changes, mode changes and identification-noise levels are requested between
blocks and take effect at the next block boundary; payload events take effect at their own
sample. In open-loop identification (seed 001, POEDM) the loop runs ``u = r + r2``; the
closed-loop law, its tuning and its state are set aside meanwhile and resume unchanged on the
switch back (a tuning that arrives meanwhile is applied to the set-aside law).
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from nanopos_common.checks import positive
from nanopos_common.jit import jit
from nanopos_common.modes import CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION
from nanopos_controller.laws import ControlLaw, control_step, get_law
from nanopos_plant.chain import discretise_chain
from nanopos_plant.daq import DaqChain
from nanopos_plant.modal import ModalPlant
from nanopos_plant.reference import Reference

__all__ = ["SampleLoop", "Block", "PlantChange"]


_LOOKAHEAD_SAMPLES = 8192


@jit
def _quantise(value, lo, hi, step):
    if value < lo:
        value = lo
    elif value > hi:
        value = hi
    if step > 0.0:
        value = np.round(value / step) * step
    return value


@jit
def _run_segment(chain, x, law_id, params, state, inputs, start, stop, limits, outputs):
    """Step samples ``start..stop-1`` in place.

    ``chain`` packs the discrete chain as ``[[a, b_u, b_n], [c, 0, d_n]]``; ``inputs`` holds
    the reference, the unit-variance identification noise and the unit-variance sensor noise
    (rows); ``limits`` is ``[dac lo, hi, step, amplifier input limit, adc lo, hi, step,
    identification std, sensor noise std]``; ``outputs`` receives ``u`` and ``y`` (rows).
    Few arguments keep numba's per-call dispatch cheap at small blocks.
    """
    n = x.shape[0]
    x_next = np.empty(n)
    drive_std, noise_std = limits[7], limits[8]
    d_n = chain[n, n + 1]
    for k in range(start, stop):
        noise = noise_std * inputs[2, k]
        y_analog = d_n * noise
        for i in range(n):
            y_analog += chain[n, i] * x[i]
        y = _quantise(y_analog, limits[4], limits[5], limits[6])
        u = control_step(law_id, params, state, inputs[0, k] + drive_std * inputs[1, k], y)
        u = _quantise(u, limits[0], limits[1], limits[2])
        if u > limits[3]:
            u = limits[3]
        elif u < -limits[3]:
            u = -limits[3]
        for i in range(n):
            acc = chain[i, n] * u + chain[i, n + 1] * noise
            for j in range(n):
                acc += chain[i, j] * x[j]
            x_next[i] = acc
        x[:] = x_next
        outputs[0, k] = u
        outputs[1, k] = y


@dataclasses.dataclass(frozen=True)
class PlantChange:
    """The plant in force from ``first_sample`` on, and why."""

    first_sample: int
    plant: ModalPlant
    reason: str


@dataclasses.dataclass(frozen=True)
class Block:
    index: int
    first_sample: int
    mode: int
    scheme: str
    reference: np.ndarray
    actuator_v: np.ndarray
    sensor_v: np.ndarray
    plant_changes: tuple[PlantChange, ...]


class SampleLoop:
    """The rig's real-time target: a plain object that a node (or a script) drives block by block.

    ``events`` must be resolved (``payload.resolve_events``). ``seed`` seeds the sensor noise and
    the identification noise (two independent streams); the streams are drawn in sample order, so
    the block size does not change them.
    """

    def __init__(self, plant: ModalPlant, daq: DaqChain, sample_time_s: float,
                 reference: Reference, *, events=(), seed: int = 0, scheme: str = "open_loop",
                 tuning: np.ndarray | None = None, identification_std_v: float = 0.0):
        sample_time_s = positive("sample_time_s", sample_time_s)
        daq.check_sample_time(sample_time_s)
        self.sample_time_s = sample_time_s
        self.daq = daq
        self.reference = reference
        self.plant = plant
        self._events = sorted(events, key=lambda e: e.time_s)
        self._chain = discretise_chain(plant, daq, sample_time_s)
        self._x = np.zeros(self._chain.a.shape[0])
        noise_seed, drive_seed = np.random.SeedSequence(seed).spawn(2)
        self._noise_rng = np.random.default_rng(noise_seed)
        self._drive_rng = np.random.default_rng(drive_seed)
        self._identification_std_v = float(identification_std_v)
        self._law: ControlLaw = get_law(scheme)
        self._params = self._law.default_params() if tuning is None else np.asarray(tuning, float)
        self._state = np.zeros(self._law.state_size)
        self._pending_law: tuple[ControlLaw, np.ndarray] | None = None
        self._base_identification_std_v = float(identification_std_v)
        self.mode = CLOSED_LOOP
        self._pending_mode: tuple[int, float] | None = None
        self._set_aside: tuple[ControlLaw, np.ndarray, np.ndarray] | None = None
        self.sample_index = 0
        self.block_index = 0
        self._packed = self._chain.packed()
        self._ahead = np.empty((3, 0))
        self._ahead_used = 0
        self.plant_changes = [PlantChange(0, plant, "initial")]

    @property
    def scheme(self) -> str:
        return self._law.name

    @property
    def tuning(self) -> np.ndarray:
        return self._params.copy()

    @property
    def controller_state(self) -> np.ndarray:
        return self._state.copy()

    def request_tuning(self, scheme: str, params) -> None:
        """Take ``params`` for law ``scheme`` at the next block boundary (last request wins)."""
        law = get_law(scheme)
        params = np.asarray(params, float)
        if params.shape != (len(law.param_names),) or not np.all(np.isfinite(params)):
            raise ValueError(f"tuning for {scheme} needs {len(law.param_names)} finite values "
                             f"{law.param_names}, got {params.tolist()}")
        self._pending_law = (law, params.copy())

    def request_mode(self, mode: int, identification_std_v: float = 0.0) -> None:
        """Switch between closed loop and open-loop identification at the next block boundary;
        ``identification_std_v`` is the noise r2 added in identification."""
        if mode not in (CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION):
            raise ValueError(
                f"mode must be {CLOSED_LOOP} or {OPEN_LOOP_IDENTIFICATION}, got {mode!r}")
        if not math.isfinite(identification_std_v) or identification_std_v < 0:
            raise ValueError(f"identification_std_v must be >= 0, got {identification_std_v!r}")
        self._pending_mode = (mode, float(identification_std_v))

    def _apply_pending(self) -> None:
        if self._pending_mode is not None:
            mode, std_v = self._pending_mode
            self._pending_mode = None
            if mode == OPEN_LOOP_IDENTIFICATION and self.mode == CLOSED_LOOP:
                self._set_aside = (self._law, self._params, self._state)
                self._law = get_law("open_loop")
                self._params, self._state = self._law.default_params(), np.zeros(0)
            elif mode == CLOSED_LOOP and self._set_aside is not None:
                self._law, self._params, self._state = self._set_aside
                self._set_aside = None
            self.mode = mode
            self._identification_std_v = (std_v if mode == OPEN_LOOP_IDENTIFICATION
                                          else self._base_identification_std_v)
        if self._pending_law is not None:
            law, params = self._pending_law
            self._pending_law = None
            if self._set_aside is not None:
                old_law, old_params, old_state = self._set_aside
                state = (law.bumpless(old_params, params, old_state) if law is old_law
                         else np.zeros(law.state_size))
                self._set_aside = (law, params, state)
            else:
                if law is self._law:
                    self._state = law.bumpless(self._params, params, self._state)
                else:
                    self._state = np.zeros(law.state_size)
                self._law, self._params = law, params

    def warm_up(self) -> None:
        """Compile (or load from the cache) the per-sample code without running a sample, for
        both layouts ``run_block`` passes: a strided window of the look-ahead (the usual case)
        and a contiguous one (a block that spans the whole look-ahead). Otherwise numba would
        compile the missing one inside the first block of a run (0.4 s)."""
        for inputs in (np.zeros((3, 2))[:, :1], np.zeros((3, 1))):
            _run_segment(self._packed, self._x.copy(), self._law.law_id, self._params,
                         self._state.copy(), inputs, 0, 0, self._limits(), np.zeros((2, 0)))

    def _limits(self) -> np.ndarray:
        return np.array([self.daq.dac.min_v, self.daq.dac.max_v, self.daq.dac.step_v,
                         self.daq.dac_input_limit_v, self.daq.adc.min_v, self.daq.adc.max_v,
                         self.daq.adc.step_v, self._identification_std_v,
                         self.daq.sensor_noise_std_v])

    def _inputs(self, n_samples: int) -> int:
        """Where the next ``n_samples`` columns start in ``self._ahead``: the reference and the
        unit-variance noise streams (rows), made ahead in chunks (the streams are the same as
        sample-by-sample draws; only the cost falls)."""
        if self._ahead_used + n_samples > self._ahead.shape[1]:
            n_new = max(n_samples, _LOOKAHEAD_SAMPLES)
            rest = self._ahead[:, self._ahead_used:]
            first = self.sample_index + rest.shape[1]
            time_s = (first + np.arange(n_new)) * self.sample_time_s
            fresh = np.vstack([self.reference.evaluate(time_s),
                               self._drive_rng.standard_normal(n_new),
                               self._noise_rng.standard_normal(n_new)])
            self._ahead = np.ascontiguousarray(np.hstack([rest, fresh]))
            self._ahead_used = 0
        start = self._ahead_used
        self._ahead_used += n_samples
        return start

    def run_block(self, n_samples: int) -> Block:
        """Run ``n_samples`` samples and return what the DAQ saw."""
        self._apply_pending()
        first = self.sample_index
        offset = self._inputs(n_samples)
        outputs = np.empty((2, n_samples))
        window = self._ahead[:, offset:offset + n_samples]     # a view: no copy per block
        limits = self._limits()
        changes = []
        start = 0
        while start < n_samples:
            stop = n_samples
            if self._events:
                event_sample = int(math.ceil(self._events[0].time_s / self.sample_time_s - 1e-9))
                if event_sample <= first + start:
                    changes.append(self._apply_event(self._events.pop(0), first + start))
                    continue
                stop = min(stop, event_sample - first)
            _run_segment(self._packed, self._x, self._law.law_id, self._params, self._state,
                         window, start, stop, limits, outputs)
            start = stop
        block = Block(self.block_index, first, self.mode, self._law.name, window[0].copy(),
                      outputs[0], outputs[1], tuple(changes))
        self.sample_index += n_samples
        self.block_index += 1
        return block

    def _apply_event(self, event, sample: int) -> PlantChange:
        self.plant = event.apply(self.plant)
        self._chain = discretise_chain(self.plant, self.daq, self.sample_time_s)
        self._packed = self._chain.packed()
        change = PlantChange(sample, self.plant, event.reason)
        self.plant_changes.append(change)
        return change
