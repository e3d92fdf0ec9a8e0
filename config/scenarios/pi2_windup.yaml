# seed 003, Fig. 7 in the graph: the anti-windup experiment of scripts/reproduce_seed003_windup.py.
# The seed 003 stage (Table 1, sensor 1 V/um, so ADC volts are um) at 50 kHz, 1 ms blocks;
# 2nd-order Butterworth reconstruction and anti-aliasing filters at the Sec. 4.4 optimum
# (849.8 Hz, docs/pi2.md); a 5 Hz, 1 um triangle. The DAC range is cut to 0.8 of the
# 10.26 V peak the run needs with an unlimited DAC (the corner pulses of the eq. 2
# feed-forward), so the DAC saturates at every tip (0.05, 0.15, 0.25 s). The conditional
# integrators carry the DAC range in the tuning (u_min_v/u_max_v): peak error after each
# saturation ~20 nm in rho - y (the plain PI2 of eq. 8 winds up to ~1.9 um). The initial
# tuning is the pi2 rule for the preset (k_p = 0.1, k_i = 7.57 k_i*, k_ii = 5.7e6); tune_for
# gives the rule no filter cut-offs, so it designs the Sec. 4.4 ones, 849.77 Hz. The estimator
# converges where the saturated DAC excites the mode and the controller retunes from it.
description: seed 003 stage, 5 Hz 1 um triangle, DAC at 0.8 of the peak voltage, pi2 with conditional integrators
duration_s: 0.3
seed: 3
pacing: lockstep
record: true
axes:
  x:
    rig:
      plant: seed003_stage
      sample_rate_hz: 50000
      block_size: 50
      daq: {dac_bits: 16, dac_min_v: -8.2086, dac_max_v: 8.2086, adc_bits: 16,
            reconstruction_cutoff_hz: 849.8, anti_aliasing_cutoff_hz: 849.8}
      reference: {kind: triangle, amplitude_v: 1.0, frequency_hz: 5}
      scheme: pi2
      tuning: {tune_for: seed003_stage}
    estimator:
      method: algebraic
    controller:
      scheme: pi2
      min_retune_interval_s: 0.01
