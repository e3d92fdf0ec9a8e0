#!/usr/bin/env python3
"""Raster scan of a calibration grating on the two-axis seed 000 stage: the picture open loop,
IRC and PI² make of it, and a payload change in the middle of a scan (``docs/raster.md``).

Set-up: X and Y of seed 000 Table I in one stage (``StageLoop``) at 30 kHz, 16-bit converters
of +-10 V, sensor noise 1e-4 V; on both axes the piezo's hysteresis (a 12 % loop over the DAC's
+-10 V) and creep (2 % per decade); a cross-coupling each way at mode 1 (``--coupling-db``,
-30 dB); a square-pillar grating sampled at the stage's true position, its pillars placed
symmetrically about the scan's centre. Lengths are µm at seed 000's sensor, 5 µm/V (sensor
volts are the stage's displacement unit, sensor gain 1, so Table I is unchanged). The fast
axis (x) is a triangle, one trace and one retrace per line; the slow axis (y) a staircase, one
step per line, taken in the middle of the retrace; the image keeps the trace only. Before the
image the fast axis runs ``--lead-lines`` lines with the slow axis on line 0.

Laws: open loop with the static feed-forward ``1 / static gain`` of the linear stage; IRC
(seed 000, eq. 16) tuned from the true first mode of each axis; PI² (seed 003, Sec. 4) tuned
likewise, with the Butterworth filters it is designed with at its Sec. 4.4 optimal cut-off
(open loop and IRC run without filters, as seed 000's rig; IRC is unstable with them). Open
loop also runs on the linear stage (coupling only) and with hysteresis or creep alone, to
tell their parts. ``--payload``: a payload moves the x axis's first mode to
``--payload-frequency-hz`` when half the lines are done; IRC kept at its old tuning against
IRC retuned at the change from the true new mode.

Prints the metrics table (image RMS error in grating heights, position RMS errors in µm,
peak DAC voltage) and writes ``raster_{open_loop,irc,pi2}.png`` and ``raster_comparison.png``
and, with ``--payload``, ``raster_payload.png`` to ``--out`` (default ``docs/figures``).

Usage: ``python scripts/raster_scan.py [--line-rate-hz 10] [--lines 64] [--payload]``
(about 15 s).
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys
import time

from bootstrap import ROOT  # noqa: E402,F401  (puts src/ packages on sys.path)

# isort: split

import numpy as np  # noqa: E402

from nanopos_bringup.plots import save_figure  # noqa: E402
from nanopos_bringup.raster_figures import (  # noqa: E402
    RasterRun,
    RasterScan,
    plot_raster_comparison,
    plot_raster_run,
    profile_row,
    raster_images,
    raster_metrics,
    trace_mask,
)
from nanopos_controller.pi2_law import pi2_loop_for  # noqa: E402
from nanopos_controller.retune import RigContext, tuning_rule  # noqa: E402
from nanopos_controller.stability import check_closed_loop  # noqa: E402
from nanopos_plant.chain import Coupling  # noqa: E402
from nanopos_plant.creep import Creep  # noqa: E402
from nanopos_plant.daq import Converter, DaqChain  # noqa: E402
from nanopos_plant.hysteresis import Hysteresis  # noqa: E402
from nanopos_plant.payload import make_event, resolve_events  # noqa: E402
from nanopos_plant.presets import load_plant  # noqa: E402
from nanopos_plant.reference import Reference, Staircase, Triangle  # noqa: E402
from nanopos_plant.topography import Grating  # noqa: E402
from nanopos_rig.sample_loop import AxisSetup, StageLoop  # noqa: E402

SAMPLE_TIME_S = 1.0 / 30000.0  # seed 000, Sec. II
SENSOR_UM_PER_V = 5.0  # seed 000, Sec. III: +-50 µm for +-10 V
DAC_RANGE_V = 10.0
SENSOR_NOISE_V = 1e-4
HYSTERESIS = Hysteresis(loop_width=0.12, stroke_v=DAC_RANGE_V)
CREEP = Creep(per_decade=0.02)
COUPLING_DB = -30.0
PLANTS = (load_plant("seed000_x"), load_plant("seed000_y"))
RUNS = (("open loop", "open_loop"), ("IRC", "irc"), ("PI²", "pi2"))


@dataclasses.dataclass(frozen=True)
class HeldUntil(Reference):
    """``reference`` delayed by ``delay_s``, held at its start value until then (the slow axis
    waits on its first line while the fast axis settles)."""

    reference: Reference
    delay_s: float

    def evaluate(self, time_s):
        return self.reference.evaluate(np.maximum(np.asarray(time_s, float) - self.delay_s, 0.0))


@dataclasses.dataclass(frozen=True)
class Raster:
    """The scan: ``lines`` lines of ``pixels`` over a square of ``scan_um`` at ``line_rate_hz``
    (trace and retrace pairs per second), after ``lead_lines`` lines on line 0; the stage's
    cross-coupling ``coupling_db`` each way."""

    scan_um: float
    lines: int
    pixels: int
    line_rate_hz: float
    lead_lines: int
    grating_um: Grating
    coupling_db: float = COUPLING_DB

    @property
    def line_s(self) -> float:
        return 1.0 / self.line_rate_hz

    @property
    def lead_s(self) -> float:
        return self.lead_lines * self.line_s

    @property
    def duration_s(self) -> float:
        return (self.lead_lines + self.lines) * self.line_s

    @property
    def half_v(self) -> float:
        return 0.5 * self.scan_um / SENSOR_UM_PER_V

    def geometry(self) -> RasterScan:
        half = 0.5 * self.scan_um
        return RasterScan(self.grating_um, (-half, half, -half, half), (self.pixels, self.lines))

    def references(self) -> tuple[Reference, Reference]:
        """The fast axis's triangle (falling from 0 at t = 0: each trace rises from a quarter
        to three quarters of a line) and the slow axis's staircase through the row centres,
        stepping at whole lines (the middle of a retrace)."""
        step_v = 2.0 * self.half_v / self.lines
        fast = Triangle(-self.half_v, self.line_rate_hz)
        slow = Staircase(step_v, self.line_s, self.lines, -self.half_v + 0.5 * step_v)
        return fast, HeldUntil(slow, self.lead_s)


def daq_for(scheme: str, plant) -> DaqChain:
    """The axis's DAQ: PI² with its filters at the Sec. 4.4 optimal cut-off, the others none."""
    converter = Converter(bits=16, min_v=-DAC_RANGE_V, max_v=DAC_RANGE_V)
    cutoff_hz = 0.0
    if scheme == "pi2":
        mode = plant.modes[0]
        cutoff_hz = pi2_loop_for(mode.omega_n_rad_s, mode.zeta, mode.sigma, cutoff_hz=None,
                                 sample_time_s=SAMPLE_TIME_S).cutoff_hz
    return DaqChain(dac=converter, adc=converter, sensor_noise_std_v=SENSOR_NOISE_V,
                    reconstruction_cutoff_hz=cutoff_hz, anti_aliasing_cutoff_hz=cutoff_hz)


def tuning_for(scheme: str, plant, daq: DaqChain) -> np.ndarray:
    """Open loop: ``u = r / static gain``; a law: its rule for the plant's true first mode."""
    if scheme == "open_loop":
        return np.array([1.0 / plant.static_gain])
    mode = plant.modes[0]
    rig = RigContext(sample_time_s=SAMPLE_TIME_S, dac_min_v=-DAC_RANGE_V, dac_max_v=DAC_RANGE_V,
                     reconstruction_cutoff_hz=daq.reconstruction_cutoff_hz,
                     anti_aliasing_cutoff_hz=daq.anti_aliasing_cutoff_hz)
    return tuning_rule(scheme)(mode.omega_n_rad_s, mode.zeta, mode.sigma, rig)


@dataclasses.dataclass(frozen=True)
class Result:
    run: RasterRun
    peak_u_v: tuple[float, float]


def run_scan(label: str, scheme: str, raster: Raster, *, hysteresis=HYSTERESIS, creep=CREEP,
             events_x=(), retune=False) -> Result:
    """One scan; with ``retune``, the x axis is retuned for its new plant at its event."""
    setups = []
    for plant, reference, events in zip(PLANTS, raster.references(), (events_x, ())):
        daq = daq_for(scheme, plant)
        setups.append(AxisSetup(plant, daq, reference, tuple(events), scheme,
                                tuning_for(scheme, plant, daq),
                                hysteresis=hysteresis, creep=creep))
    couplings = (Coupling(0, 1, raster.coupling_db), Coupling(1, 0, raster.coupling_db))
    grating_v = Grating(raster.grating_um.pitch / SENSOR_UM_PER_V,
                        raster.grating_um.step_height,
                        raster.grating_um.origin_x / SENSOR_UM_PER_V,
                        raster.grating_um.origin_y / SENSOR_UM_PER_V)
    loop = StageLoop(setups, SAMPLE_TIME_S, couplings=couplings, seed=0, grating=grating_v)
    total = int(round(raster.duration_s / SAMPLE_TIME_S))
    cuts = [total]
    if retune and events_x:
        cuts = [int(math.ceil(events_x[0].time_s / SAMPLE_TIME_S - 1e-9)), total]
    blocks, done = [], 0
    for cut in cuts:
        if done:   # at the event's sample: the new tuning and the new plant start together
            new_plant = events_x[0].apply(PLANTS[0])
            loop.request_tuning(0, scheme, tuning_for(scheme, new_plant, setups[0].daq))
        blocks.append(loop.run_stage_block(cut - done))
        done = cut

    def joined(axis, field):
        return np.concatenate([getattr(b.axes[axis], field) for b in blocks])

    x_cmd, y_cmd = (SENSOR_UM_PER_V * joined(a, "reference") for a in (0, 1))
    x_true, y_true = (SENSOR_UM_PER_V * joined(a, "position") for a in (0, 1))
    height = np.concatenate([b.height for b in blocks])
    imaged = np.arange(total) * SAMPLE_TIME_S >= raster.lead_s
    run = RasterRun(label, x_cmd, y_cmd, x_true, y_true, height, trace_mask(x_cmd) & imaged)
    peaks = tuple(float(np.max(np.abs(joined(a, "actuator_v")))) for a in (0, 1))
    return Result(run, peaks)


def print_table(rows) -> None:
    header = ("run", "image RMS error (heights)", "x RMS (µm)", "y RMS (µm)", "peak |u| x, y (V)")
    widths = [max(len(str(r[i])) for r in rows + [header]) for i in range(len(header))]
    for row in [header, tuple("-" * w for w in widths)] + rows:
        print("| " + " | ".join(str(c).ljust(w) for c, w in zip(row, widths)) + " |")


def table_row(label: str, result: Result, scan: RasterScan, rows=None) -> tuple:
    metrics = raster_metrics(result.run, scan, rows)
    return (label, f"{metrics.image_rms_error:.3f}", f"{metrics.x_rms_error:.3f}",
            f"{metrics.y_rms_error:.3f}", f"{result.peak_u_v[0]:.2f}, {result.peak_u_v[1]:.2f}")


def irc_margin(tuned_for, stage) -> float:
    """The modulus margin of IRC tuned for ``tuned_for`` closed around ``stage`` (mode 1)."""
    mode = stage.modes[0]
    params = tuning_for("irc", tuned_for, daq_for("irc", tuned_for))
    return check_closed_loop("irc", params, mode.omega_n_rad_s, mode.zeta, mode.sigma,
                             sample_time_s=SAMPLE_TIME_S).modulus_margin


def scan_runs(raster: Raster, scan: RasterScan, out: pathlib.Path, title: str) -> None:
    """Open loop on the linear and the nonlinear stage, IRC and PI²: the table and figures."""
    rows, shown = [], []
    for label, note, hysteresis, creep in (
            ("open loop, linear stage", " (no hysteresis, no creep)", None, None),
            ("open loop, hysteresis only", "", HYSTERESIS, None),
            ("open loop, creep only", "", None, CREEP)):
        result = run_scan(label, "open_loop", raster, hysteresis=hysteresis, creep=creep)
        rows.append(table_row(label + note, result, scan))
        shown = shown or [result]    # the linear stage: the comparison's first column
    for label, scheme in RUNS:
        result = run_scan(label, scheme, raster)
        shown.append(result)
        rows.append(table_row(label, result, scan))
        save_figure(plot_raster_run(result.run, scan, f"Raster scan, {label}: hysteresis, "
                                    f"creep and {raster.coupling_db:g} dB coupling on both "
                                    "axes"),
                    out / f"raster_{scheme}.png")
    save_figure(plot_raster_comparison([r.run for r in shown], scan, title),
                out / "raster_comparison.png")
    print_table(rows)


def payload_runs(raster: Raster, scan: RasterScan, out: pathlib.Path, frequency_hz: float):
    """IRC not retuned vs retuned at a payload on x when half the lines are done."""
    change_line = raster.lines // 2
    at_s = raster.lead_s + change_line * raster.line_s
    events = resolve_events([make_event({"time_s": at_s,
                                         "first_mode_frequency_hz": frequency_hz})], PLANTS[0])
    heavy = events[0].apply(PLANTS[0])
    stale_margin, retuned_margin = irc_margin(PLANTS[0], heavy), irc_margin(heavy, heavy)
    f1_hz = PLANTS[0].modes[0].omega_n_rad_s / (2 * math.pi)
    stale = run_scan(f"IRC not retuned (modulus margin {stale_margin:.3f} after)", "irc", raster,
                     events_x=events)
    retuned = run_scan(f"IRC retuned at the change (modulus margin {retuned_margin:.3f})", "irc",
                       raster, events_x=events, retune=True)
    rows = [table_row(f"{name}, {part}", result, scan, part_rows)
            for name, result in (("IRC not retuned", stale), ("IRC retuned", retuned))
            for part, part_rows in (("before", slice(0, change_line)),
                                    ("after", slice(change_line, None)))]
    print(f"\npayload at {at_s:g} s (image line {change_line}): x first mode {f1_hz:.1f} -> "
          f"{frequency_hz:g} Hz (added mass {events[0].added_mass_ratio:.2f} m); modulus "
          f"margin on the new stage: not retuned {stale_margin:.3f}, retuned "
          f"{retuned_margin:.3f}")
    print_table(rows)
    true = raster_images(stale.run, scan).true
    profiles = [profile_row(true, change_line // 2),
                profile_row(true, (change_line + raster.lines) // 2)]
    save_figure(plot_raster_comparison(
        [stale.run, retuned.run], scan,
        f"IRC, payload on x at image line {change_line}: first mode {f1_hz:.1f} -> "
        f"{frequency_hz:g} Hz", profile_rows=profiles, change_row=change_line,
        change_label="payload"), out / "raster_payload.png")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    parser.add_argument("--pitch-um", type=float, default=10.0, help="grating pitch (µm)")
    parser.add_argument("--step-height", type=float, default=1.0,
                        help="grating step height (the image's unit; metrics are per step)")
    parser.add_argument("--scan-um", type=float, default=40.0,
                        help="side of the scanned square (µm; the DAC reaches about 50)")
    parser.add_argument("--line-rate-hz", type=float, default=10.0,
                        help="lines (trace + retrace) per second")
    parser.add_argument("--lines", type=int, default=64, help="image lines (rows)")
    parser.add_argument("--pixels", type=int, default=64, help="pixels per line")
    parser.add_argument("--lead-lines", type=int, default=4,
                        help="lines run on line 0 before the image starts")
    parser.add_argument("--coupling-db", type=float, default=COUPLING_DB,
                        help="cross-coupling each way at mode 1 (dB; -200 for none)")
    parser.add_argument("--payload", action="store_true",
                        help="also the payload run: IRC not retuned vs retuned")
    parser.add_argument("--payload-frequency-hz", type=float, default=505.0,
                        help="the x axis's first mode after the payload (716.2 Hz before)")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs" / "figures",
                        help="folder of the PNGs")
    args = parser.parse_args(argv)
    if args.lines < 2 or args.pixels < 2 or args.lead_lines < 0:
        parser.error("--lines and --pixels must be >= 2, --lead-lines >= 0")
    if not (args.scan_um > 0 and args.line_rate_hz > 0 and args.pitch_um > 0):
        parser.error("--scan-um, --line-rate-hz and --pitch-um must be > 0")
    quarter_um = 0.25 * args.pitch_um   # pillars symmetric about the scan's centre
    raster = Raster(args.scan_um, args.lines, args.pixels, args.line_rate_hz, args.lead_lines,
                    Grating(args.pitch_um, args.step_height, quarter_um, quarter_um),
                    args.coupling_db)
    scan = raster.geometry()
    args.out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    print(f"{args.lines} lines of {args.pixels} pixels over {args.scan_um:g} µm at "
          f"{args.line_rate_hz:g} lines/s ({raster.duration_s:g} s simulated, "
          f"{args.lead_lines} lead-in lines); grating pitch {args.pitch_um:g} µm, coupling "
          f"{args.coupling_db:g} dB")
    scan_runs(raster, scan, args.out,
              f"Raster scan of a {args.pitch_um:g} µm grating at {args.line_rate_hz:g} lines/s "
              "(trace only): the linear stage in open loop, then hysteresis, creep and "
              "coupling under three laws")
    if args.payload:
        payload_runs(raster, scan, args.out, args.payload_frequency_hz)
    print(f"\nfigures in {args.out}; wall time {time.perf_counter() - started:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
