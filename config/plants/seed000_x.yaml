# X axis of the two-axis serial-kinematic stage, seed 000 Table I.
# Each mode: sigma^2 / (s^2 + 2 zeta omega s + omega^2), omega = 2 pi frequency_hz.
# From amplifier-input volts to sensor volts (the FRF of seed 000, Sec. III).
description: seed 000 Table I, X axis
modes:
  - {frequency_hz: 716.2, zeta: 0.011, sigma: 3200}
  - {frequency_hz: 1294.0, zeta: 0.0008, sigma: 250}
  - {frequency_hz: 1578.0, zeta: 0.0008, sigma: 350}
  - {frequency_hz: 2325.0, zeta: 0.0001, sigma: 800}
