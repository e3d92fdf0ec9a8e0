# seed 001 Sec. 5: the PZT stage of eq. 1 (56 Hz, unit gain) at 10 kHz under PI + adaptive
# notch, tracking a 1 Hz, 1 V triangle; the resonance drops to 40 Hz at 6 s. The POEDM
# supervisor (Algorithm 1) sees the loop leave its error band, switches to open-loop
# identification with unit-variance Gaussian noise r2, the estimator identifies the stage, the
# controller re-centres the notch from those estimates only, and the supervisor closes the loop
# again. Disturbance: sigma_n^2 = 1e-6 on y (Sec. 5.2).
description: POEDM with an adaptive notch, 56 -> 40 Hz at 6 s
duration_s: 9.0
seed: 1
pacing: lockstep
record: true
axes:
  x:
    rig:
      plant: seed001_stage
      sample_rate_hz: 10000
      block_size: 10
      daq: {dac_bits: 0, adc_bits: 0, dac_min_v: -20, dac_max_v: 20, adc_min_v: -20,
            adc_max_v: 20, sensor_noise_std_v: 1.0e-3}
      reference: {kind: triangle, amplitude_v: 1.0, frequency_hz: 1.0}
      events: [{time_s: 6.0, kind: set_mode, mode: 1, omega_n_rad_s: 251.32741228718345,
                sigma: 251.32741228718345}]
      scheme: anf
      tuning: {tune_for: seed001_stage}
    estimator:
      method: delta_rls
    controller:
      scheme: anf
      retune_from_mode: identification
      min_frequency_hz: 10.0
    supervisor:
      closed_loop_observer: error_growth
      error_growth_limit: 3.0
      min_closed_loop_s: 0.5
      min_identification_s: 1.0
      identification_std_v: 1.0
      min_estimates: 3
      estimate_tolerance: 0.02
