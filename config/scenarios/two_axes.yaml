# Both axes of the seed 000 stage at once, each with its own rig, estimator and controller
# under its namespace (/x, /y), one recording: the X axis as in default.yaml (a payload moves
# f1 from 716 Hz to 505 Hz at 0.1 s), the Y axis as in payload_down.yaml (mass removed at
# 0.1 s, f1 505 -> 716 Hz). The axes are not coupled; each rig keeps its own lockstep.
description: X and Y axes together, each IRC retuned online after its payload change
duration_s: 0.3
seed: 1
pacing: lockstep
record: true
axes:
  x:
    rig:
      plant: seed000_x
      sample_rate_hz: 30000
      block_size: 30
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      reference: {kind: triangle, amplitude_v: 0.2, frequency_hz: 35}
      events: [{time_s: 0.1, first_mode_frequency_hz: 505}]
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
      sample_rate_hz: 30000
      block_size: 30
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.15e-4}
      reference: {kind: triangle, amplitude_v: 0.2, frequency_hz: 35}
      events: [{time_s: 0.1, first_mode_frequency_hz: 716.2}]
      scheme: irc
      tuning: {tune_for: seed000_y}
    estimator:
      method: algebraic
    controller:
      scheme: irc
      min_retune_interval_s: 0.01
