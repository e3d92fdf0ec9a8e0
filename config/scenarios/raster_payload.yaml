# A raster scan with a payload change in the middle: the stage and scan of raster.yaml under
# IRC with integral tracking. At 3.2 s a payload moves the X axis's first mode from 716 Hz to 505 Hz.
# The scan's own drive cannot identify it: in closed loop through the hysteresis the
# algebraic estimator converged 3 times in 6400 blocks, to 69-590 Hz (docs/raster.md). So the
# lab, which knows it changed the payload, asks X's POEDM supervisor (seed 001) for an open-loop
# identification at 3.3 s (`identify_at_s`; live: `~/identify`): 2 V rms noise r2 drives the
# stage, the delta-RLS tracker identifies it, the controller retunes from those estimates only
# (`retune_from_mode: identification`), and the loop closes again once three estimates agree.
# `nanopos report` images the scan before and after the change; the lines scanned during the
# identification are the price.
description: raster scan under IRC with a payload change at 3.2 s, identified and retuned online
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
      reference: {kind: triangle, amplitude_v: -4.0, frequency_hz: 5.0}
      events: [{time_s: 3.2, first_mode_frequency_hz: 505}]
      scheme: irc
      tuning: {tune_for: seed000_x}
    estimator:
      method: delta_rls
      settings: {prefilter_cutoff_hz: 1000.0}
    controller:
      scheme: irc
      retune_from_mode: identification
      min_retune_interval_s: 0.01
    supervisor:
      identify_at_s: [3.3]
      min_identification_s: 0.05
      identification_std_v: 2.0
  y:
    rig:
      plant: seed000_y
      block_size: 30
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: staircase, step_v: 0.25, step_duration_s: 0.2, n_steps: 32,
                  offset_v: -4.0}
      scheme: irc
      tuning: {tune_for: seed000_y}
