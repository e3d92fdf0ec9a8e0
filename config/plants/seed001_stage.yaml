# The PZT stage of seed 001, eq. 1: G(s) = ws^2 / (s^2 + 2 xi ws s + ws^2), unit static gain,
# ws = 2 pi 56 Hz, xi = 0.01 (Sec. 5). In this project's form sigma = ws.
description: seed 001 eq. 1 (56 Hz, unit gain)
modes:
  - {frequency_hz: 56.0, zeta: 0.01, sigma: 351.85837720205683}
