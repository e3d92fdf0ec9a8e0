# The default run: X axis of seed 000, 0.2 V step, a payload event that moves the first
# mode from 716 Hz to 505 Hz at 0.15 s, 60 dB-class sensor noise.
description: seed 000 X axis, step response and payload event, open loop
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
      reference: {kind: step, amplitude_v: 0.2, start_s: 0.001}
      events: [{time_s: 0.15, first_mode_frequency_hz: 505}]
      scheme: open_loop
