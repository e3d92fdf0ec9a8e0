# The reason for integral control (seed 000 Sec. I, seed 001 Sec. 1, seed 003 Sec. 1): the
# X axis of seed 000 with the piezo's hysteresis (12 % loop) and creep (2 % per decade), a
# 2 Hz triangle over most of the stroke, three ways at once (three rigs, one recording):
# calibrated open loop (k_ff = 1 / static gain), IRC with integral tracking, both tuned for
# the nominal stage, and PI² with conditional integrators on seed 003's stage (0.8 um of its
# stroke), since seed 003's rule gives no stable PI² on seed 000's stage. `nanopos report` shows the
# loops: y against r, wide open loop, closed by integral action.
description: hysteresis and creep, open loop against IRC and PI² (2 Hz triangle)
duration_s: 1.0
seed: 4
pacing: lockstep
record: true
axes:
  open:
    rig: &piezo_x
      plant: seed000_x
      block_size: 300
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      hysteresis: {loop_width: 0.12, shape: 1.0}
      creep: {per_decade: 0.02}
      reference: {kind: triangle, amplitude_v: 4.0, frequency_hz: 2.0}
      scheme: open_loop
      tuning: {k_ff: 1.9575}
  irc:
    rig:
      <<: *piezo_x
      scheme: irc
      tuning: {tune_for: seed000_x}
  pi2:                     # seed 003's own stage: its rule has no stable PI² on seed 000's
    rig:
      plant: seed003_stage
      sample_rate_hz: 50000
      block_size: 500
      daq: {dac_bits: 16, adc_bits: 16, reconstruction_cutoff_hz: 849.8,
            anti_aliasing_cutoff_hz: 849.8, sensor_noise_std_v: 1.0e-5}
      hysteresis: {loop_width: 0.12, shape: 1.0}
      creep: {per_decade: 0.02}
      reference: {kind: triangle, amplitude_v: 0.8, frequency_hz: 2.0}
      scheme: pi2
      tuning: {tune_for: seed003_stage}
