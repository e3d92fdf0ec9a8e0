# What the instrument images (seed 000 Sec. I: raster scanning in scanning probe microscopy):
# the X/Y stage of seed 000 with hysteresis, creep and cross-coupling (config/stages/
# seed000_xy_piezo.yaml) scans a calibration grating (pitch 1 unit, pillars 1 high) in
# calibrated open loop and with IRC's integral tracking, and seed 003's stage with the same
# front end (seed003_xy_piezo.yaml) a grating of pitch 0.1 um under PI² with conditional
# integrators (seed 003's rule has no stable PI² on seed 000's stage). The fast axis (x)
# tracks a 5 Hz triangle (10 lines/s, trace and retrace) over most of the stroke, falling
# from 0 at t = 0 so that each trace rises from a quarter to three quarters of a period; the
# slow axis (y) a staircase of 32 lines, one trace/retrace pair per step, stepping at whole
# periods, the middle of a retrace, so that each trace is at one y: 6.4 s. Each stage's rig
# samples the grating at the stage's true position (`/<stage>/scan`); `nanopos report` images
# it at the commanded positions against the true grating. The pillars' edges sit a quarter of
# a line pitch off the lines (origin), so that no line runs along an edge.
description: raster scan of a grating, open loop against IRC and PI², hysteresis and creep on
duration_s: 6.4
seed: 7
pacing: lockstep
record: true
stages:
  open: {preset: seed000_xy_piezo, axes: [open_x, open_y], grating: &grating {pitch: 1.0, step_height: 1.0, origin_x: 0.125,
                                                              origin_y: 0.125}}
  irc: {preset: seed000_xy_piezo, axes: [irc_x, irc_y], grating: *grating}
  pi2: {preset: seed003_xy_piezo, axes: [pi2_x, pi2_y],
        grating: {pitch: 0.1, step_height: 1.0, origin_x: 0.0125, origin_y: 0.0125}}
axes:
  open_x:
    rig: &fast
      plant: seed000_x
      block_size: 300
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: triangle, amplitude_v: -4.0, frequency_hz: 5.0}
      scheme: open_loop
      tuning: {k_ff: 1.9575}
  open_y:
    rig: &slow
      plant: seed000_y
      block_size: 300
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: staircase, step_v: 0.25, step_duration_s: 0.2, n_steps: 32,
                  offset_v: -4.0}
      scheme: open_loop
      tuning: {k_ff: 1.9813}
  irc_x: {rig: {<<: *fast, scheme: irc, tuning: {tune_for: seed000_x}}}
  irc_y: {rig: {<<: *slow, scheme: irc, tuning: {tune_for: seed000_y}}}
  pi2_x:
    rig: &fast_pi2
      sample_rate_hz: 50000
      block_size: 500
      reference: {kind: triangle, amplitude_v: -0.8, frequency_hz: 5.0}
      scheme: pi2
      tuning: {tune_for: seed003_stage}
  pi2_y:
    rig:
      <<: *fast_pi2
      reference: {kind: staircase, step_v: 0.05, step_duration_s: 0.2, n_steps: 32,
                  offset_v: -0.8}
