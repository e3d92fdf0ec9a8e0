# The default run: seed 000 X axis under IRC damping and tracking, pre-tuned for the nominal
# stage, tracking a 0.2 V, 35 Hz triangle; a payload moves the first mode from
# 716 Hz to 505 Hz at 0.1 s. The algebraic estimator and the controller retune the IRC online.
description: seed 000 X axis, IRC retuned online after a payload event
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
