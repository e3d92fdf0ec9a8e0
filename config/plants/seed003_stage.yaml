# Long-range serial-kinematic stage of seed 003, Table 1: x'' + 2 zeta w0 x' + w0^2 x = beta0 u,
# beta0 = 2.36e6 um/(V s^2), so sigma = sqrt(beta0) with displacement in um.
# Used with amplifier gain 1 and a sensor of 1 V/um, so that the DAQ-to-ADC path is
# W_aa G W_rc as in the paper's analysis (Sec. 2).
description: seed 003 Table 1
modes:
  - {frequency_hz: 781.0, zeta: 0.0139, sigma: 1536.2291495737216}
