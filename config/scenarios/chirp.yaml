# seed 000 Sec. III / Fig. 2 in the graph: the open-loop X axis driven by one 10-1800 Hz,
# 0.2 V linear chirp over 2 s, then 0.5 s at rest; 0.1 mV RMS sensor noise. Record it and fit
# the stage to it with `nanopos identify RUN` (docs/identify.md).
description: open-loop 10-1800 Hz chirp for identification (nanopos identify)
duration_s: 2.5
seed: 5
pacing: lockstep
record: true
axes:
  x:
    rig:
      plant: seed000_x
      sample_rate_hz: 20000
      block_size: 20
      daq: {sensor_noise_std_v: 1.0e-4}
      reference: {kind: chirp, amplitude_v: 0.2, start_hz: 10, stop_hz: 1800, duration_s: 2.0}
