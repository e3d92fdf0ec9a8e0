# A raster scan with a payload change in the middle: the stage of raster.yaml under IRC with
# integral tracking, each axis with its estimator and controller. At 3.2 s a payload moves
# the X axis's first mode from 716 Hz to 505 Hz; the estimator re-identifies it and the
# controller retunes online. `nanopos report` images the scan before and after the change.
description: raster scan under IRC with a payload change at 3.2 s, retuned online
duration_s: 6.4
seed: 8
pacing: lockstep
record: true
stages:
  xy: {preset: seed000_xy_piezo, axes: [x, y], grating: {pitch: 1.0, step_height: 1.0,
                                                                     origin_x: 0.125, origin_y: 0.125}}
axes:
  x:
    rig:
      plant: seed000_x
      block_size: 30
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: triangle, amplitude_v: 4.0, frequency_hz: 5.0}
      events: [{time_s: 3.2, first_mode_frequency_hz: 505}]
      scheme: irc
      tuning: {tune_for: seed000_x}
    estimator:
      method: algebraic
    controller:
      scheme: irc
      min_retune_interval_s: 0.01
  y:
    rig:
      plant: seed000_y
      block_size: 30
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: staircase, step_v: 0.25, step_duration_s: 0.2, n_steps: 32,
                  offset_v: -4.0}
      scheme: irc
      tuning: {tune_for: seed000_y}
