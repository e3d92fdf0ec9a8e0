# The plant's true modal parameters, published by the rig at start and on every change.
# Mode i contributes sigma_i^2 / (s^2 + 2 zeta_i omega_i s + omega_i^2); mode 1 comes first.
std_msgs/Header header
uint64 first_sample         # first sample index the parameters hold from
float64[] omega_n_rad_s
float64[] zeta
float64[] sigma
float64 static_gain         # sum of sigma_i^2 / omega_i^2 (sensor volts per actuator volt)
string reason               # why they changed: initial, payload event, set-mode event
