# One block of the rig's sample loop: every sample the real-time target took in it.
# header.stamp is the simulation time of the block's first sample.
std_msgs/Header header
uint64 block                # block index, 0 for the first block of the run
uint64 first_sample         # sample index of reference[0] since the start of the run
float64 sample_time_s       # sampling period of the arrays below
uint8 mode                  # SupervisorMode.mode the rig ran this block in
string scheme               # control law the rig ran this block with (open_loop, irc, ...)
float64[] reference         # reference r at each sample, in sensor volts
float64[] actuator_v        # DAC output u at each sample (volts at the amplifier input)
float64[] sensor_v          # ADC reading y at each sample (sensor volts)
