"""The rig's sample loop: stage, DAQ chains, piezo front ends and control laws stepped sample
by sample, for one axis or several axes of one stage.

The linear chain from the DAC outputs to the ADC inputs, with the stage's cross-couplings, is
discretised exactly (``nanopos_plant.chain``). The nonlinear parts (converter clipping and
quantisation, the amplifier limit, the piezo's hysteresis and creep, the hysteresis
compensator) and the control laws run per sample inside one compiled function (numba), so a
block never waits on Python or ROS. Per sample ``k`` and axis ``a``::

    y_a,k = ADC_a(C_a x_k + D_n,a n_a,k)
    u_a,k = DAC_a(H^-1_a(law_a(r_a,k + r2_a,k, y_a,k)))    (H^-1 when feed-forward is on)
    v_a,k = C_a(H_a(u_a,k))                               (hysteresis, creep: when modelled)
    x_{k+1} = A_d x_k + sum_a (B_u,a v_a,k + B_n,a n_a,k)

with ``n`` the sensor noise and ``r2`` the Gaussian identification noise (zero unless asked
for). Tunings, law changes, mode changes and identification-noise levels are requested between
blocks and take effect at the next block boundary; payload events take effect at their own
sample. In open-loop identification (seed 001, POEDM) an axis runs ``u = r + r2``; its
closed-loop law, its tuning and its state are set aside meanwhile (a tuning that arrives
meanwhile is applied to the set-aside law) and resume on the switch back as the law's
``resume`` says: the notch laws bumplessly, at the reference, the others as set aside. With a
grating (``nanopos_plant.topography``) the loop also samples its height at the stage's true
position, as the probe of an SPM does.
"""
from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple, Sequence

import numpy as np

from nanopos_common.checks import positive
from nanopos_common.jit import jit
from nanopos_common.modes import CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION
from nanopos_controller.laws import ControlLaw, control_step, get_law
from nanopos_plant.chain import Coupling, discretise_stage
from nanopos_plant.creep import Creep, creep_step
from nanopos_plant.daq import DaqChain
from nanopos_plant.hysteresis import Hysteresis, play_operator_step
from nanopos_plant.modal import ModalPlant
from nanopos_plant.reference import Reference
from nanopos_plant.topography import Grating, grating_height

__all__ = ["AxisSetup", "StageLoop", "SampleLoop", "Block", "StageBlock", "PlantChange"]

_LOOKAHEAD_SAMPLES = 8192
_LIMITS = 9         # per axis: DAC range and step, amplifier limit, ADC range and step, noise
_FRONT_HEADER = _LIMITS + 3   # then: plays of H, plays of H^-1, creep modes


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
def _measure(chain, x, row, noise_v, front):
    """The ADC reading of one axis: row ``row`` of the packed chain, its noise, its limits."""
    n = x.shape[0]
    m = (chain.shape[0] - n) // 2
    y_analog = chain[row, n + m + row - n] * noise_v
    for j in range(n):
        y_analog += chain[row, j] * x[j]
    return _quantise(y_analog, front[4], front[5], front[6])


@jit
def _limit(u, front):
    """The DAC's range and step, then the amplifier's input limit."""
    u = _quantise(u, front[0], front[1], front[2])
    if u > front[3]:
        return front[3]
    if u < -front[3]:
        return -front[3]
    return u


@jit
def _front_views(front, front_state):
    """An axis's front end as views of its rows: the plays of H, of H^-1 and the creep modes
    (their counts first; 0 when not modelled), each operator's packed values and state."""
    n_h, n_inverse, n_creep = int(front[9]), int(front[10]), int(front[11])
    inverse_at = _FRONT_HEADER + 1 + 2 * n_h
    creep_at = inverse_at + 1 + 2 * n_inverse
    return (n_h, n_inverse, n_creep,
            front[_FRONT_HEADER:inverse_at], front_state[:n_h],
            front[inverse_at:creep_at], front_state[n_h:n_h + n_inverse],
            front[creep_at:creep_at + 2 * n_creep],
            front_state[n_h + n_inverse:n_h + n_inverse + n_creep])


@jit
def _drive(law_id, params, state, front, front_state, r, y):
    """``(u, v)`` of one axis and sample: the law's output through the compensator, the DAC and
    the amplifier's limit, and what reaches the stage through hysteresis and creep."""
    n_h, n_inverse, n_creep, h, h_plays, inverse, inverse_plays, creep, creep_modes = \
        _front_views(front, front_state)
    u = control_step(law_id, params, state, r, y)
    if n_inverse > 0:
        u = play_operator_step(inverse, inverse_plays, u)
    u = _limit(u, front)
    v = u
    if n_h > 0:
        v = play_operator_step(h, h_plays, v)
    if n_creep > 0:
        v = creep_step(creep, creep_modes, v)
    return u, v


@jit
def _advance(chain, x, x_next, drive, noise):
    """``x <- A x + sum_a (B_u,a v_a + B_n,a n_a)``."""
    n = x.shape[0]
    m = drive.shape[0]
    for i in range(n):
        acc = 0.0
        for a in range(m):
            acc += chain[i, n + a] * drive[a] + chain[i, n + m + a] * noise[a]
        for j in range(n):
            acc += chain[i, j] * x[j]
        x_next[i] = acc
    x[:] = x_next


@jit
def _scan(chain, x, front, outputs, k):
    """The true positions and the grating's height there, for one sample."""
    n = x.shape[0]
    m = outputs.shape[0]
    for i in range(m):
        position = 0.0
        for j in range(n):
            position += chain[n + m + i, j] * x[j]
        outputs[i, 2, k] = position
    outputs[0, 3, k] = grating_height(front[m, 1:5], outputs[0, 2, k], outputs[1, 2, k])


@jit
def _run_segment(chain, x, law_ids, params, states, front, front_state, inputs, start, stop,
                 outputs):
    """Step samples ``start..stop-1`` of every axis in place.

    ``chain`` packs the discrete stage of ``n`` states and ``m`` axes as rows
    ``[a | b_u | b_n]`` (``n``), ``[c | 0 | diag(d_n)]`` (``m``) and the true positions
    ``[p | 0 | 0]`` (``m``). Per axis ``i``: ``inputs[i]`` holds the reference, the unit-variance
    identification noise and the unit-variance sensor noise (rows); ``front[i]`` is
    ``[dac lo, hi, step, amplifier input limit, adc lo, hi, step, identification std, sensor
    noise std, plays of H, plays of H^-1, creep modes, H packed, H^-1 packed, creep packed]``,
    with the front end's states in ``front_state[i]``; ``outputs[i]`` receives ``u`` and ``y``
    (rows). The last row of ``front`` is the scan, ``[on, grating packed]``: when on,
    ``outputs[i, 2]`` receives the true positions and ``outputs[0, 3]`` the grating's height
    at the true position of axes 0 and 1. One axis takes a path of its own, with its rows
    taken once per segment rather than once per sample. Few arguments keep numba's per-call
    dispatch cheap at small blocks.
    """
    n = x.shape[0]
    m = law_ids.shape[0]
    x_next = np.empty(n)
    scanning = front[m, 0] > 0.0
    noise = np.empty(m)
    drive = np.empty(m)
    if m == 1:
        law_id, p0, s0, f0 = law_ids[0], params[0], states[0], front[0]
        n_h, n_inverse, n_creep, h, h_plays, inverse, inverse_plays, creep, creep_modes = \
            _front_views(f0, front_state[0])
        d_n = chain[n, n + 1]
        for k in range(start, stop):
            noise_v = f0[8] * inputs[0, 2, k]
            y_analog = d_n * noise_v
            for j in range(n):
                y_analog += chain[n, j] * x[j]
            y = _quantise(y_analog, f0[4], f0[5], f0[6])
            u = control_step(law_id, p0, s0, inputs[0, 0, k] + f0[7] * inputs[0, 1, k], y)
            if n_inverse > 0:
                u = play_operator_step(inverse, inverse_plays, u)
            u = _limit(u, f0)
            v = u
            if n_h > 0:
                v = play_operator_step(h, h_plays, v)
            if n_creep > 0:
                v = creep_step(creep, creep_modes, v)
            for i in range(n):
                acc = chain[i, n] * v + chain[i, n + 1] * noise_v
                for j in range(n):
                    acc += chain[i, j] * x[j]
                x_next[i] = acc
            x[:] = x_next
            outputs[0, 0, k] = u
            outputs[0, 1, k] = y
        return
    for k in range(start, stop):
        for i in range(m):
            noise[i] = front[i, 8] * inputs[i, 2, k]
        for i in range(m):
            y = _measure(chain, x, n + i, noise[i], front[i])
            u, drive[i] = _drive(law_ids[i], params[i], states[i], front[i], front_state[i],
                                 inputs[i, 0, k] + front[i, 7] * inputs[i, 1, k], y)
            outputs[i, 0, k] = u
            outputs[i, 1, k] = y
        if scanning:
            _scan(chain, x, front, outputs, k)
        _advance(chain, x, x_next, drive, noise)


@dataclasses.dataclass(frozen=True)
class PlantChange:
    """The plant in force from ``first_sample`` on, and why."""

    first_sample: int
    plant: ModalPlant
    reason: str


class Block(NamedTuple):
    """What one axis's DAQ saw in one block (``position``: the stage's true displacement); a
    tuple, as one is built per axis and block (a frozen dataclass takes 3-4 us)."""

    index: int
    first_sample: int
    mode: int
    scheme: str
    reference: np.ndarray
    actuator_v: np.ndarray
    sensor_v: np.ndarray
    plant_changes: tuple[PlantChange, ...]
    position: np.ndarray | None = None


class StageBlock(NamedTuple):
    """One block of every axis, and the grating's height at the true position when scanned."""

    index: int
    first_sample: int
    axes: tuple[Block, ...]
    height: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class AxisSetup:
    """One axis of a stage as the rig runs it.

    ``events`` must be resolved (``payload.resolve_events``). ``hysteresis`` and ``creep``
    model the piezo's front end (None: linear); ``hysteresis_feedforward`` puts the
    hysteresis model's exact inverse between the law and the DAC, the compensator a lab would
    run (it needs ``hysteresis``).
    """

    plant: ModalPlant
    daq: DaqChain
    reference: Reference
    events: tuple = ()
    scheme: str = "open_loop"
    tuning: np.ndarray | None = None
    identification_std_v: float = 0.0
    hysteresis: Hysteresis | None = None
    creep: Creep | None = None
    hysteresis_feedforward: bool = False

    def __post_init__(self):
        if self.hysteresis_feedforward and self.hysteresis is None:
            raise ValueError("hysteresis_feedforward needs a hysteresis model to invert")


class _Axis:
    """The block-boundary bookkeeping of one axis: its law, tuning and mode, what is requested
    for the next block, and its plant and events."""

    def __init__(self, setup: AxisSetup):
        self.daq = setup.daq
        self.reference = setup.reference
        self.plant = setup.plant
        self.events = sorted(setup.events, key=lambda e: e.time_s)
        self.law: ControlLaw = get_law(setup.scheme)
        self.params = (self.law.default_params() if setup.tuning is None
                       else np.asarray(setup.tuning, float))
        self.state = np.zeros(self.law.state_size)
        self.pending_law: tuple[ControlLaw, np.ndarray] | None = None
        self.base_identification_std_v = float(setup.identification_std_v)
        self.identification_std_v = self.base_identification_std_v
        self.mode = CLOSED_LOOP
        self.pending_mode: tuple[int, float] | None = None
        self.set_aside: tuple[ControlLaw, np.ndarray, np.ndarray] | None = None
        self.plant_changes = [PlantChange(0, setup.plant, "initial")]

    def request_tuning(self, scheme: str, params) -> None:
        law = get_law(scheme)
        params = np.asarray(params, float)
        if params.shape != (len(law.param_names),) or not np.all(np.isfinite(params)):
            raise ValueError(f"tuning for {scheme} needs {len(law.param_names)} finite values "
                             f"{law.param_names}, got {params.tolist()}")
        self.pending_law = (law, params.copy())

    @property
    def next_mode(self) -> int:
        """The mode from the next block boundary on: the one requested, else the current."""
        return self.mode if self.pending_mode is None else self.pending_mode[0]

    def request_mode(self, mode: int, identification_std_v: float) -> None:
        if mode not in (CLOSED_LOOP, OPEN_LOOP_IDENTIFICATION):
            raise ValueError(
                f"mode must be {CLOSED_LOOP} or {OPEN_LOOP_IDENTIFICATION}, got {mode!r}")
        if not math.isfinite(identification_std_v) or identification_std_v < 0:
            raise ValueError(f"identification_std_v must be >= 0, got {identification_std_v!r}")
        self.pending_mode = (mode, float(identification_std_v))

    def apply_pending(self, reference_v: float) -> bool:
        """Swap in what was requested; True when the law, its tuning or its state changed.
        ``reference_v``: the reference at the next sample, the drive a law resumes at."""
        changed = False
        if self.pending_mode is not None:
            mode, std_v = self.pending_mode
            self.pending_mode = None
            if mode == OPEN_LOOP_IDENTIFICATION and self.mode == CLOSED_LOOP:
                self.set_aside = (self.law, self.params, self.state)
                self.law = get_law("open_loop")
                self.params, self.state = self.law.default_params(), np.zeros(0)
                changed = True
            elif mode == CLOSED_LOOP and self.set_aside is not None:
                self.law, self.params, set_aside_state = self.set_aside
                self.state = self.law.resume(self.params, set_aside_state, reference_v)
                self.set_aside = None
                changed = True
            self.mode = mode
            self.identification_std_v = (std_v if mode == OPEN_LOOP_IDENTIFICATION
                                         else self.base_identification_std_v)
        if self.pending_law is not None:
            law, params = self.pending_law
            self.pending_law = None
            if self.set_aside is not None:
                old_law, old_params, old_state = self.set_aside
                state = (law.bumpless(old_params, params, old_state) if law is old_law
                         else np.zeros(law.state_size))
                self.set_aside = (law, params, state)
            else:
                if law is self.law:
                    self.state = law.bumpless(self.params, params, self.state)
                else:
                    self.state = np.zeros(law.state_size)
                self.law, self.params = law, params
                changed = True
        return changed

    def limits(self) -> np.ndarray:
        return np.array([self.daq.dac.min_v, self.daq.dac.max_v, self.daq.dac.step_v,
                         self.daq.dac_input_limit_v, self.daq.adc.min_v, self.daq.adc.max_v,
                         self.daq.adc.step_v, self.identification_std_v,
                         self.daq.sensor_noise_std_v])


def _front_end(setup: AxisSetup, sample_time_s: float) -> tuple[np.ndarray, int]:
    """The axis's packed front end (``_run_segment``) and the size of its state."""
    hysteresis = setup.hysteresis.operator() if setup.hysteresis is not None else None
    inverse = hysteresis.inverse() if setup.hysteresis_feedforward else None
    n_h = 0 if hysteresis is None else hysteresis.thresholds_v.size
    n_inverse = 0 if inverse is None else inverse.thresholds_v.size
    n_creep = 0 if setup.creep is None or setup.creep.per_decade == 0 else setup.creep.decades
    parts = [np.array([n_h, n_inverse, n_creep], float)]
    parts.append(hysteresis.packed() if hysteresis is not None else np.zeros(1))
    parts.append(inverse.packed() if inverse is not None else np.zeros(1))
    if n_creep:
        parts.append(setup.creep.packed(sample_time_s))
    return np.concatenate(parts), n_h + n_inverse + n_creep


def _padded(rows: Sequence[np.ndarray], width: int | None = None) -> np.ndarray:
    width = max([r.size for r in rows] + [1]) if width is None else width
    out = np.zeros((len(rows), width))
    for i, row in enumerate(rows):
        out[i, :row.size] = row
    return out


class StageLoop:
    """The rig's real-time target for one stage of one or several axes: a plain object that a
    node (or a script) drives block by block.

    ``seed`` seeds every axis's sensor noise and identification noise (two independent streams
    each); the streams are drawn in sample order, so the block size does not change them.
    ``couplings`` are the stage's cross-couplings (``nanopos_plant.chain.Coupling``, axes by
    their index); ``grating`` the sample scanned by axes 0 and 1 (None: no scan).
    """

    def __init__(self, axes: Sequence[AxisSetup], sample_time_s: float, *,
                 couplings: Sequence[Coupling] = (), seed: int = 0,
                 grating: Grating | None = None):
        sample_time_s = positive("sample_time_s", sample_time_s)
        if not axes:
            raise ValueError("a stage needs at least one axis")
        if grating is not None and len(axes) < 2:
            raise ValueError("a raster scan needs two axes (x and y) in one stage")
        for setup in axes:
            setup.daq.check_sample_time(sample_time_s)
        self.sample_time_s = sample_time_s
        self.couplings = tuple(couplings)
        self.axes = [_Axis(setup) for setup in axes]
        n_axes = len(self.axes)
        streams = np.random.SeedSequence(seed).spawn(2 * n_axes)
        self._noise_rngs = [np.random.default_rng(streams[2 * i]) for i in range(n_axes)]
        self._drive_rngs = [np.random.default_rng(streams[2 * i + 1]) for i in range(n_axes)]
        fronts = [_front_end(setup, sample_time_s) for setup in axes]
        scan = np.zeros(_LIMITS) if grating is None else np.concatenate([[1.0], grating.packed()])
        self._front = _padded([np.concatenate([np.zeros(_LIMITS), f]) for f, _ in fronts]
                              + [scan])
        self._front_state = np.zeros((n_axes, max([size for _, size in fronts] + [1])))
        self.scanning = grating is not None
        self._events_left = sum(len(axis.events) for axis in self.axes)
        self._set_limits()
        self._packed = self._pack_chain()
        self._x = np.zeros(self._packed.shape[1] - 2 * n_axes)
        self.sample_index = 0
        self.block_index = 0
        self._ahead = np.empty((n_axes, 3, 0))
        self._ahead_used = 0
        self._sync_laws()

    # --- the stage's linear part ------------------------------------------------------------
    def _pack_chain(self) -> np.ndarray:
        stage = discretise_stage([a.plant for a in self.axes], [a.daq for a in self.axes],
                                 self.sample_time_s, self.couplings)
        n, m = stage.a.shape[0], len(self.axes)
        out = np.zeros((n + 2 * m, n + 2 * m))
        out[:n, :n], out[:n, n:n + m], out[:n, n + m:] = stage.a, stage.b_u, stage.b_n
        out[n:n + m, :n] = stage.c
        out[n + np.arange(m), n + m + np.arange(m)] = stage.d_n
        out[n + m:, :n] = stage.position
        return out

    # --- laws -------------------------------------------------------------------------------
    def _sync_laws(self) -> None:
        """The compiled loop's view of the axes' laws, tunings and states."""
        self._law_ids = np.array([a.law.law_id for a in self.axes], dtype=np.int64)
        self._params = _padded([a.params for a in self.axes])
        self._states = _padded([a.state for a in self.axes])

    def _collect_states(self) -> None:
        for i, axis in enumerate(self.axes):
            axis.state = self._states[i, :axis.law.state_size].copy()

    def request_tuning(self, axis: int, scheme: str, params) -> None:
        """Take ``params`` for law ``scheme`` on ``axis`` at the next block boundary (last
        request wins)."""
        self.axes[axis].request_tuning(scheme, params)

    def request_mode(self, axis: int, mode: int, identification_std_v: float = 0.0) -> None:
        """Switch ``axis`` between closed loop and open-loop identification at the next block
        boundary; ``identification_std_v`` is the noise r2 added in identification."""
        self.axes[axis].request_mode(mode, identification_std_v)

    def _apply_pending(self) -> None:
        if not any(a.pending_law is not None or a.pending_mode is not None for a in self.axes):
            return
        self._collect_states()
        time_s = np.array([self.sample_index * self.sample_time_s])
        if any([axis.apply_pending(float(axis.reference.evaluate(time_s)[0]))
                for axis in self.axes]):
            self._sync_laws()
        self._set_limits()

    def warm_up(self) -> None:
        """Compile (or load from the cache) the per-sample code without running a sample, for
        both layouts ``run_block`` passes: a strided window of the look-ahead (the usual case)
        and a contiguous one (a block that spans the whole look-ahead). Otherwise numba would
        compile the missing one inside the first block of a run (0.4 s)."""
        m = len(self.axes)
        for inputs in (np.zeros((m, 3, 2))[:, :, :1], np.zeros((m, 3, 1))):
            _run_segment(self._packed, self._x.copy(), self._law_ids, self._params,
                         self._states.copy(), self._front, self._front_state.copy(), inputs, 0,
                         0, np.zeros((m, 4, 0)))

    def _set_limits(self) -> None:
        for i, axis in enumerate(self.axes):
            self._front[i, :_LIMITS] = axis.limits()

    # --- inputs -----------------------------------------------------------------------------
    def _refill(self, n_samples: int) -> None:
        n_new = max(n_samples, _LOOKAHEAD_SAMPLES)
        rest = self._ahead[:, :, self._ahead_used:]
        first = self.sample_index + rest.shape[2]
        time_s = (first + np.arange(n_new)) * self.sample_time_s
        fresh = np.stack([np.vstack([axis.reference.evaluate(time_s),
                                     self._drive_rngs[i].standard_normal(n_new),
                                     self._noise_rngs[i].standard_normal(n_new)])
                          for i, axis in enumerate(self.axes)])
        self._ahead = np.ascontiguousarray(np.concatenate([rest, fresh], axis=2))
        self._ahead_used = 0

    def _inputs(self, n_samples: int) -> int:
        """Where the next ``n_samples`` columns start in ``self._ahead``: per axis the reference
        and the unit-variance noise streams (rows), made ahead in chunks (the streams are the
        same as sample-by-sample draws; only the cost falls)."""
        if self._ahead_used + n_samples > self._ahead.shape[2]:
            self._refill(n_samples)
        start = self._ahead_used
        self._ahead_used += n_samples
        return start

    # --- a block ----------------------------------------------------------------------------
    def run_stage_block(self, n_samples: int) -> StageBlock:
        """Run ``n_samples`` samples of every axis and return what the DAQ saw."""
        first = self.sample_index
        blocks, height = self._run(n_samples)
        return StageBlock(self.block_index - 1, first, blocks, height)

    def _run(self, n_samples: int):
        self._apply_pending()
        m = len(self.axes)
        first = self.sample_index
        offset = self._inputs(n_samples)
        outputs = np.empty((m, 4, n_samples))
        window = self._ahead[:, :, offset:offset + n_samples]     # a view: no copy per block
        changes: list[list[PlantChange]] = [[] for _ in range(m)] if self._events_left else []
        start = 0
        while start < n_samples:
            stop = n_samples
            event_axis, event_sample = self._next_event() if self._events_left else (None, 0)
            if event_axis is not None:
                if event_sample <= first + start:
                    changes[event_axis].append(self._apply_event(event_axis, first + start))
                    continue
                stop = min(stop, event_sample - first)
            _run_segment(self._packed, self._x, self._law_ids, self._params, self._states,
                         self._front, self._front_state, window, start, stop, outputs)
            start = stop
        blocks = tuple(Block(self.block_index, first, axis.mode, axis.law.name,
                             window[i, 0].copy(), outputs[i, 0], outputs[i, 1],
                             tuple(changes[i]) if changes else (),
                             outputs[i, 2] if self.scanning else None)
                       for i, axis in enumerate(self.axes))
        self.sample_index += n_samples
        self.block_index += 1
        return blocks, (outputs[0, 3] if self.scanning else None)

    def _next_event(self):
        best_axis, best_sample = None, None
        for i, axis in enumerate(self.axes):
            if axis.events:
                sample = int(math.ceil(axis.events[0].time_s / self.sample_time_s - 1e-9))
                if best_sample is None or sample < best_sample:
                    best_axis, best_sample = i, sample
        return best_axis, best_sample

    def _apply_event(self, axis_index: int, sample: int) -> PlantChange:
        axis = self.axes[axis_index]
        event = axis.events.pop(0)
        self._events_left -= 1
        axis.plant = event.apply(axis.plant)
        self._packed = self._pack_chain()
        change = PlantChange(sample, axis.plant, event.reason)
        axis.plant_changes.append(change)
        return change


class SampleLoop(StageLoop):
    """One axis: the stage loop with the single-axis interface the estimator's, the
    controller's and the papers' scripts drive."""

    def __init__(self, plant: ModalPlant, daq: DaqChain, sample_time_s: float,
                 reference: Reference, *, events=(), seed: int = 0, scheme: str = "open_loop",
                 tuning: np.ndarray | None = None, identification_std_v: float = 0.0,
                 hysteresis: Hysteresis | None = None, creep: Creep | None = None,
                 hysteresis_feedforward: bool = False):
        super().__init__([AxisSetup(plant, daq, reference, tuple(events), scheme, tuning,
                                    identification_std_v, hysteresis, creep,
                                    hysteresis_feedforward)], sample_time_s, seed=seed)

    @property
    def _axis(self) -> _Axis:
        return self.axes[0]

    @property
    def daq(self) -> DaqChain:
        return self._axis.daq

    @property
    def reference(self) -> Reference:
        return self._axis.reference

    @property
    def plant(self) -> ModalPlant:
        return self._axis.plant

    @property
    def plant_changes(self) -> list[PlantChange]:
        return self._axis.plant_changes

    @property
    def mode(self) -> int:
        return self._axis.mode

    @property
    def scheme(self) -> str:
        return self._axis.law.name

    @property
    def tuning(self) -> np.ndarray:
        return self._axis.params.copy()

    @property
    def controller_state(self) -> np.ndarray:
        return self._states[0, :self._axis.law.state_size].copy()

    def request_tuning(self, scheme: str, params) -> None:   # noqa: D102 (the stage's, axis 0)
        super().request_tuning(0, scheme, params)

    def request_mode(self, mode: int, identification_std_v: float = 0.0) -> None:  # noqa: D102
        super().request_mode(0, mode, identification_std_v)

    def run_block(self, n_samples: int) -> Block:
        """Run ``n_samples`` samples and return what the DAQ saw."""
        return self._run(n_samples)[0][0]
