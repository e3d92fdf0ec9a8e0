# One block reduced to scalars, for live plotters that choke on arrays (rqt_plot, PlotJuggler):
# the last sample of each signal and the block's tracking error.
std_msgs/Header header      # stamp: simulation time of the block's last sample
uint64 block
float64 reference_v         # r at the last sample
float64 actuator_v          # u at the last sample
float64 sensor_v            # y at the last sample
float64 tracking_error_v    # y - r at the last sample
float64 tracking_error_rms_v  # RMS of y - r over the block
