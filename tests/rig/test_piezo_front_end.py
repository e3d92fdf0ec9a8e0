"""The piezo's front end (hysteresis, creep) measured through the rig's sample loop as a lab
would: the loop a slow triangle draws and the creep of a held step in open loop, what integral
action (IRC with its tracking integral, seed 003's PI²) leaves of them, and what the
hysteresis compensator leaves of the loop.

Set-up: the seed 000 X axis (Table I, first mode 716.2 Hz) at 30 kHz (12 s of it cost about
0.1 s, so the creep runs need no lower rate), 16-bit converters; the DAC spans +-12 V so that
the closed loops keep 2 V of headroom above the hysteresis's 10 V stroke; the ADC +-10 V (the
sensor reaches +-5.2 V). A loop's width is its widest vertical opening (descending minus
ascending branch at one drive) over the output's peak-to-peak, on one full cycle from tip to
tip (docs/stage_nonlinear.md); the stage's static gain scales both, so the sensor's volts are
used as they come. PI² runs behind its Butterworth filters at the Sec. 4.4 optimum for Table I
(771.7 Hz), and its open-loop baseline on the same DAQ chain.
"""
import math

import numpy as np
import pytest

from nanopos_controller.pi2_law import pi2_loop_for
from nanopos_controller.retune import RigContext, tuning_rule
from nanopos_plant.creep import Creep
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.hysteresis import Hysteresis
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Step, Triangle
from nanopos_rig.sample_loop import SampleLoop

SAMPLE_TIME_S = 1.0 / 30e3
STAGE = load_plant("seed000_x")
MODE = STAGE.modes[0]
STROKE_V = 10.0                     # the hysteresis's stroke: a full-stroke triangle is +-10 V
DAC = Converter(16, -12.0, 12.0)
ADC = Converter(16)
PLAIN = DaqChain(dac=DAC, adc=ADC)
SETTLE_S = 0.01                     # averaging half-window: many periods of every mode


def _pi2_daq() -> DaqChain:
    cutoff_hz = pi2_loop_for(MODE.omega_n_rad_s, MODE.zeta, MODE.sigma, cutoff_hz=None,
                             sample_time_s=SAMPLE_TIME_S).cutoff_hz
    return DaqChain(dac=DAC, adc=ADC, reconstruction_cutoff_hz=cutoff_hz,
                    anti_aliasing_cutoff_hz=cutoff_hz)


def _closed_loop(scheme: str) -> tuple[DaqChain, np.ndarray]:
    """The DAQ chain and the tuning of ``scheme`` from Table I's first mode (the rules the
    controller runs, ``retune.tuning_rule``)."""
    daq = PLAIN if scheme == "irc" else _pi2_daq()
    rig = RigContext(sample_time_s=SAMPLE_TIME_S, dac_min_v=DAC.min_v, dac_max_v=DAC.max_v,
                     reconstruction_cutoff_hz=daq.reconstruction_cutoff_hz,
                     anti_aliasing_cutoff_hz=daq.anti_aliasing_cutoff_hz)
    return daq, tuning_rule(scheme)(MODE.omega_n_rad_s, MODE.zeta, MODE.sigma, rig)


def _run(reference, duration_s, daq=PLAIN, **kwargs):
    loop = SampleLoop(STAGE, daq, SAMPLE_TIME_S, reference, **kwargs)
    return loop.run_block(int(round(duration_s / SAMPLE_TIME_S)) + 1)


def _last_cycle(frequency_hz: float) -> slice:
    """One full cycle of ``Triangle`` (it starts at 0 rising): from its first top to the next."""
    return slice(int(round(0.25 / frequency_hz / SAMPLE_TIME_S)),
                 int(round(1.25 / frequency_hz / SAMPLE_TIME_S)) + 1)


def loop_width(drive: np.ndarray, output: np.ndarray) -> float:
    """Widest vertical opening of the loop ``output`` against ``drive`` (one full cycle),
    descending minus ascending branch on a grid over the drive's inner 98 %, over the output's
    peak-to-peak."""
    rising = np.gradient(drive) > 0
    grid = np.linspace(drive.min(), drive.max(), 1001)[10:-10]
    branch = {}
    for name, mask in (("up", rising), ("down", ~rising)):
        order = np.argsort(drive[mask], kind="stable")
        branch[name] = np.interp(grid, drive[mask][order], output[mask][order])
    return float(np.max(branch["down"] - branch["up"]) / np.ptp(output))


def _mean_at(signal: np.ndarray, time_s: float) -> float:
    """The mean over +-SETTLE_S around ``time_s``: averages out the modes' ringing (mode 4,
    2325 Hz, zeta 1e-4, still rings at 0.2 % of a step after 1 s)."""
    lo, hi = (int(round((time_s + s) / SAMPLE_TIME_S)) for s in (-SETTLE_S, SETTLE_S))
    return float(signal[lo:hi].mean())


def creep_per_decade(sensor_v: np.ndarray, step_v: float) -> float:
    """Growth of the held response from 1 s to 10 s after the step (at sample 0), over the
    step's size ``step_v`` in sensor volts."""
    return (_mean_at(sensor_v, 10.0) - _mean_at(sensor_v, 1.0)) / step_v


def _open_loop_step_size(sensor_v: np.ndarray) -> float:
    """The open-loop step's size: the sensor over 10-30 ms after it, once the first mode's
    ringing has mostly died out (its time constant 1 / (zeta omega_n) = 20 ms) and before the
    creep has added more than 0.4 % (its first mode: 0.1 s)."""
    return _mean_at(sensor_v, 0.02)


# --- open loop: what a lab measures to fit the model ----------------------------------------

@pytest.mark.parametrize("width", [0.10, 0.15])
def test_a_slow_full_stroke_triangle_draws_the_configured_loop(width):
    """1 Hz is quasi-static for the 716 Hz stage: the sensor against the DAC voltage opens by
    the configured width within 5 % (measured: 0.1000, 0.1500); the method's own floor, the
    linear stage's loop (the sample delay and the first mode's ringing after each corner), is
    0.07 %, below 1 % of the widths."""
    block = _run(Triangle(STROKE_V, 1.0), 1.25, hysteresis=Hysteresis(loop_width=width))
    cycle = _last_cycle(1.0)
    assert block.actuator_v.max() == pytest.approx(STROKE_V, abs=DAC.step_v)   # full stroke
    assert loop_width(block.actuator_v[cycle], block.sensor_v[cycle]) == pytest.approx(
        width, rel=0.05)
    linear = _run(Triangle(STROKE_V, 1.0), 1.25)
    assert loop_width(linear.actuator_v[cycle], linear.sensor_v[cycle]) < 0.01 * width


@pytest.mark.parametrize("per_decade", [0.02, 0.04])
def test_a_held_step_creeps_by_the_configured_amount_per_decade(per_decade):
    """A 5 V step held for 10 s: the sensor grows from 1 s to 10 s by the configured fraction of
    the step within 5 % (measured: 1.4 % low at 0.02; 1 % of it is the creep operator's own
    departure from the log law, docs/stage_nonlinear.md, the rest the creep already in the
    step's size at 20 ms)."""
    block = _run(Step(5.0), 10.0 + 2 * SETTLE_S, creep=Creep(per_decade=per_decade))
    growth = creep_per_decade(block.sensor_v, _open_loop_step_size(block.sensor_v))
    assert growth == pytest.approx(per_decade, rel=0.05)


# --- closed loop: what integral action leaves ------------------------------------------------

@pytest.mark.parametrize("scheme", ["irc", "pi2"])
def test_integral_action_shrinks_the_hysteresis_loop_at_least_20_times(scheme):
    """A 12 % loop, creep off. The open loop draws it with a full-stroke 0.2 Hz triangle on the
    DAC; the closed loop tracks a 0.2 Hz triangle over the same sensor stroke, and its loop is
    the sensor against the reference. Measured: IRC 0.0012 (100 times narrower), PI² 0.00027
    (450 times). 0.2 Hz rather than 1 Hz: the hysteresis is rate-independent, but IRC's loop is
    type 1, and at 1 Hz its tracking lag alone (the Butterworth design's 1.06 ms) opens 0.0041
    on the linear stage, leaving 0.0057 in all (21 times; PI² 0.0013, 90 times)."""
    daq, tuning = _closed_loop(scheme)
    hysteresis = Hysteresis(loop_width=0.12)
    frequency_hz = 0.2
    cycle = _last_cycle(frequency_hz)
    duration_s = 1.25 / frequency_hz
    opened = _run(Triangle(STROKE_V, frequency_hz), duration_s, daq, hysteresis=hysteresis)
    open_width = loop_width(opened.actuator_v[cycle], opened.sensor_v[cycle])
    assert open_width == pytest.approx(0.12, rel=0.05)
    amplitude_v = 0.5 * np.ptp(opened.sensor_v[cycle])
    closed = _run(Triangle(amplitude_v, frequency_hz), duration_s, daq, hysteresis=hysteresis,
                  scheme=scheme, tuning=tuning)
    closed_width = loop_width(closed.reference[cycle], closed.sensor_v[cycle])
    print(f"{scheme}: open {open_width:.4f}, closed {closed_width:.5f}, "
          f"{open_width / closed_width:.0f} times")
    # the same stroke: the law drives the DAC over the full stroke too (within 2 %)
    assert np.max(np.abs(closed.actuator_v[cycle])) == pytest.approx(STROKE_V, rel=0.02)
    assert closed_width <= open_width / 20.0


@pytest.mark.parametrize("scheme", ["irc", "pi2"])
def test_integral_action_stops_the_creep_at_least_50_times(scheme):
    """2 % per decade, hysteresis off. The open loop holds a 5 V step on the DAC (2.56 V at the
    sensor); the closed loop a 2.5 V reference step. Creep per decade: growth of the sensor
    from 1 s to 10 s over the step. Measured: open 0.0196-0.0198, IRC -2.6e-5 (750 times less),
    PI² 1.6e-6: what is left is the ADC's step (0.3 mV, 1.2e-4 of the step) averaged; the law's
    output falls instead (IRC: 4.73 V at 1 s, 4.64 V at 11 s)."""
    daq, tuning = _closed_loop(scheme)
    creep = Creep(per_decade=0.02)
    duration_s = 10.0 + 2 * SETTLE_S
    opened = _run(Step(5.0), duration_s, daq, creep=creep)
    open_creep = creep_per_decade(opened.sensor_v, _open_loop_step_size(opened.sensor_v))
    assert open_creep == pytest.approx(0.02, rel=0.05)
    step_v = 2.5
    closed = _run(Step(step_v), duration_s, daq, creep=creep, scheme=scheme, tuning=tuning)
    closed_creep = creep_per_decade(closed.sensor_v, step_v)
    print(f"{scheme}: open {open_creep:.4f}, closed {closed_creep:.2e} per decade")
    assert _mean_at(closed.sensor_v, 1.0) == pytest.approx(step_v, abs=1e-3)   # it tracks
    assert abs(closed_creep) <= open_creep / 50.0
    # the creep went into the drive: the law's output falls by about the creep's growth
    drive_fall = 1.0 - _mean_at(closed.actuator_v, 10.0) / _mean_at(closed.actuator_v, 1.0)
    assert drive_fall == pytest.approx(0.02, rel=0.25)


# --- the feed-forward compensator ------------------------------------------------------------

@pytest.mark.parametrize("width", [0.10, 0.15])
def test_the_exact_inverse_leaves_only_the_linear_stage_and_quantisation(width):
    """With ``hysteresis_feedforward`` the open loop (``u = H^-1(r)``) draws, against the
    reference, the linear stage's loop (0.07 %: the sample delay and the first mode's ringing
    after the corners) within 2 ADC steps over the peak-to-peak; the hysteresis's share is
    gone. What remains of it is quantisation: the DAC's step seen through H, rung up by the
    first mode, moves the sensor by at most 4 ADC steps from the linear stage's record
    (measured: 1-3 steps on 15 % of the samples)."""
    cycle = _last_cycle(1.0)
    compensated = _run(Triangle(STROKE_V, 1.0), 1.25, hysteresis=Hysteresis(loop_width=width),
                       hysteresis_feedforward=True)
    linear = _run(Triangle(STROKE_V, 1.0), 1.25)
    ptp_v = np.ptp(compensated.sensor_v[cycle])
    compensated_width = loop_width(compensated.reference[cycle], compensated.sensor_v[cycle])
    linear_width = loop_width(linear.reference[cycle], linear.sensor_v[cycle])
    print(f"width {width}: compensated {compensated_width:.5f}, linear {linear_width:.5f}")
    assert compensated_width < 0.01 * width
    assert abs(compensated_width - linear_width) <= 2 * ADC.step_v / ptp_v
    assert np.max(np.abs(compensated.sensor_v - linear.sensor_v)) <= 4 * ADC.step_v + 1e-12
    # the compensator does act: the DAC voltage departs from the reference by the loop's size
    assert np.max(np.abs(compensated.actuator_v - linear.actuator_v)) > 0.5 * width * STROKE_V
    assert math.isclose(np.max(compensated.actuator_v), STROKE_V, abs_tol=DAC.step_v)
