# seed 000 Sec. IV-A in the graph: the open-loop X axis excited by 0.2 V steps, a payload at
# 0.05 s moving f1 from 716 Hz to 505 Hz, a second step at 0.06 s to excite the loaded stage;
# the algebraic estimator runs beside the rig. Noise: 60 dB SNR on the step response
# (y settles at 0.2 x 0.511 = 0.102 V, noise 1e-4 V RMS). Ideal converters: a 16-bit +-10 V
# ADC alone adds about as much noise as 60 dB.
description: open-loop steps and a payload event, algebraic estimator
duration_s: 0.12
seed: 3
pacing: lockstep
record: true
axes:
  x:
    rig:
      plant: seed000_x
      daq: {dac_bits: 0, adc_bits: 0, sensor_noise_std_v: 1.0e-4}
      reference:
        - {kind: step, amplitude_v: 0.2, start_s: 0.001}
        - {kind: step, amplitude_v: 0.2, start_s: 0.06}
      events: [{time_s: 0.05, first_mode_frequency_hz: 505}]
    estimator:
      method: algebraic
