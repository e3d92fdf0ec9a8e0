# What the instrument images (seed 000 Sec. I: raster scanning in scanning probe microscopy):
# the X/Y stage of seed 000 with hysteresis, creep and cross-coupling (config/stages/
# seed000_xy_piezo.yaml) scans a calibration grating (pitch 1 um, pillars 1 high), three
# ways at once: calibrated open loop, IRC with integral tracking, PI² with conditional
# integrators. The fast axis (x) tracks a 20 Hz triangle (40 lines/s, trace and retrace) over
# 8 um, the slow axis (y) a staircase of 32 lines, one line pair per step. Each stage's rig
# samples the grating at the stage's true position (`/<stage>/scan`); `nanopos report` images
# it at the commanded positions against the true grating.
description: raster scan of a grating, open loop against IRC and PI², hysteresis and creep on
duration_s: 1.6
seed: 7
pacing: lockstep
record: true
stages:
  open: {preset: seed000_xy_piezo, axes: [open_x, open_y], grating: &grating {pitch: 1.0, step_height: 1.0}}
  irc: {preset: seed000_xy_piezo, axes: [irc_x, irc_y], grating: *grating}
  pi2: {preset: seed000_xy_piezo, axes: [pi2_x, pi2_y], grating: *grating}
axes:
  open_x:
    rig: &fast
      plant: seed000_x
      block_size: 300
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: triangle, amplitude_v: 4.0, frequency_hz: 20.0}
      scheme: open_loop
      tuning: {k_ff: 1.9575}
  open_y:
    rig: &slow
      plant: seed000_y
      block_size: 300
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: staircase, step_v: 0.25, step_duration_s: 0.05, n_steps: 32,
                  offset_v: -4.0}
      scheme: open_loop
      tuning: {k_ff: 1.9813}
  irc_x: {rig: {<<: *fast, scheme: irc, tuning: {tune_for: seed000_x}}}
  irc_y: {rig: {<<: *slow, scheme: irc, tuning: {tune_for: seed000_y}}}
  pi2_x: {rig: {<<: *fast, scheme: pi2, tuning: {tune_for: seed000_x}}}
  pi2_y: {rig: {<<: *slow, scheme: pi2, tuning: {tune_for: seed000_y}}}
