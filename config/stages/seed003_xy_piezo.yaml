# Two axes of the seed 003 stage (Table 1, 781 Hz; sensor 1 V/um), each with the piezo's
# nonlinear front end and -30 dB of cross-coupling at mode 1, for the PI² runs: seed 003's
# tuning rule gives no stable PI² on the seed 000 stage (its lightly damped higher modes), and
# the scenarios refuse it (tune_for runs the controller's stability check).
axes:
  x:
    plant: seed003_stage
    daq: {dac_bits: 16, dac_min_v: -10.0, dac_max_v: 10.0, adc_bits: 16,
          reconstruction_cutoff_hz: 849.8, anti_aliasing_cutoff_hz: 849.8,
          sensor_noise_std_v: 1.0e-5}
    hysteresis: {loop_width: 0.12, shape: 1.0}
    creep: {per_decade: 0.02, first_time_constant_s: 0.1, decades: 4}
  y:
    plant: seed003_stage
    daq: {dac_bits: 16, dac_min_v: -10.0, dac_max_v: 10.0, adc_bits: 16,
          reconstruction_cutoff_hz: 849.8, anti_aliasing_cutoff_hz: 849.8,
          sensor_noise_std_v: 1.0e-5}
    hysteresis: {loop_width: 0.12, shape: 1.0}
    creep: {per_decade: 0.02, first_time_constant_s: 0.1, decades: 4}
couplings:
  - {from: x, to: y, gain_db: -30, modes: [1]}
  - {from: y, to: x, gain_db: -30, modes: [1]}
