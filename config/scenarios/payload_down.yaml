# seed 000 Sec. IV-B, Case 3 in one axis: the Y axis under IRC tuned for its nominal parameters
# tracks a 0.2 V, 35 Hz triangle; at 0.1 s mass is removed and f1 moves from 505 Hz to 716 Hz
# (the X axis's f1, which the paper mimicked by running the Y tuning on the X axis). The
# algebraic estimator and the controller retune the IRC in closed loop. Noise: 60 dB SNR on y
# (y tracks r in closed loop: RMS 0.2 / sqrt(3) = 0.115 V, noise 1.15e-4 V RMS).
description: Y axis, payload removed at 0.1 s (505 -> 716 Hz), IRC retuned online
duration_s: 0.3
seed: 1
pacing: lockstep
record: true
axes:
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
