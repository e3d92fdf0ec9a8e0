"""A raster scan through the stage loop, imaged as the instrument would: with hysteresis and
creep on, integral action (IRC) images the grating better than the calibrated open loop."""
import numpy as np

from nanopos_bringup.raster_figures import RasterRun, RasterScan, raster_metrics, trace_mask
from nanopos_controller.retune import RigContext, tuning_rule
from nanopos_plant.creep import Creep
from nanopos_plant.daq import Converter, DaqChain
from nanopos_plant.hysteresis import Hysteresis
from nanopos_plant.presets import load_plant
from nanopos_plant.reference import Staircase, Triangle
from nanopos_plant.topography import Grating
from nanopos_rig.sample_loop import AxisSetup, StageLoop

SAMPLE_TIME_S = 1 / 30e3
LINES, LINE_PERIOD_S, AMPLITUDE = 16, 0.2, 4.0
GRATING = Grating(pitch=1.0, step_height=1.0, origin_x=0.25, origin_y=0.25)


def _image_error(scheme: str) -> float:
    daq = DaqChain(dac=Converter(16), adc=Converter(16), sensor_noise_std_v=1e-4)
    front = dict(hysteresis=Hysteresis(0.12, 10.0), creep=Creep(0.02))
    axes = []
    step = 2 * AMPLITUDE / LINES
    for plant, reference in ((load_plant("seed000_x"), Triangle(AMPLITUDE, 1 / LINE_PERIOD_S)),
                             (load_plant("seed000_y"), Staircase(step, LINE_PERIOD_S, LINES,
                                                                 -AMPLITUDE + step / 2))):
        mode = plant.modes[0]
        tuning = (np.array([1.0 / plant.static_gain]) if scheme == "open_loop" else
                  tuning_rule(scheme)(mode.omega_n_rad_s, mode.zeta, mode.sigma,
                                      RigContext(sample_time_s=SAMPLE_TIME_S)))
        axes.append(AxisSetup(plant, daq, reference, scheme=scheme, tuning=tuning, **front))
    loop = StageLoop(axes, SAMPLE_TIME_S, seed=4, grating=GRATING)
    block = loop.run_stage_block(int(LINES * LINE_PERIOD_S / SAMPLE_TIME_S))
    x, y = block.axes
    run = RasterRun(scheme, x.reference, y.reference, x.position, y.position, block.height,
                    trace_mask(x.reference))
    scan = RasterScan(GRATING, (-AMPLITUDE, AMPLITUDE, -AMPLITUDE, AMPLITUDE), (32, LINES))
    return raster_metrics(run, scan).image_rms_error


def test_integral_action_images_the_grating_better_than_open_loop():
    """Measured: 0.47 grating heights open loop, 0.34 with IRC (what is left is IRC's lag on
    the 5 Hz line, docs/raster.md)."""
    open_loop, irc = _image_error("open_loop"), _image_error("irc")
    assert irc < 0.8 * open_loop, (open_loop, irc)
