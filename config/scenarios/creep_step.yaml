# Creep after a held step: the X axis of seed 000 with the piezo's creep (2 % per decade from
# 0.1 s) and hysteresis, a 3 V step held for 4 s, in calibrated open loop and under IRC with
# integral tracking (two rigs, one recording). Open loop, y keeps growing by 2 % of the step
# per decade of time; integral action holds it at the reference.
description: creep after a held step, open loop against IRC
duration_s: 4.0
seed: 5
pacing: lockstep
record: true
axes:
  open:
    rig: &piezo_x
      plant: seed000_x
      sample_rate_hz: 10000
      block_size: 100
      daq: {dac_bits: 16, adc_bits: 16, sensor_noise_std_v: 1.0e-4}
      hysteresis: {loop_width: 0.12, shape: 1.0}
      creep: {per_decade: 0.02}
      reference: {kind: step, amplitude_v: 3.0, start_s: 0.01}
      scheme: open_loop
      tuning: {k_ff: 1.9575}
  irc:
    rig:
      <<: *piezo_x
      scheme: irc
      tuning: {tune_for: seed000_x}
