# Y axis of the two-axis serial-kinematic stage, seed 000 Table I.
description: seed 000 Table I, Y axis
modes:
  - {frequency_hz: 505.0, zeta: 0.013, sigma: 2250}
  - {frequency_hz: 1235.0, zeta: 0.0005, sigma: 250}
  - {frequency_hz: 1578.0, zeta: 0.0008, sigma: 100}
  - {frequency_hz: 2325.0, zeta: 0.0001, sigma: 400}
