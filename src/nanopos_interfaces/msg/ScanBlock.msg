# One block of a raster scan: the sample's height under the probe, taken by the rig at the
# stage's true position each sample (what a scanning probe microscope records).
# header.stamp is the simulation time of the block's first sample.
std_msgs/Header header
uint64 block                # block index, as in the axes' SensorBlock
uint64 first_sample         # sample index of height[0] since the start of the run
float64 sample_time_s       # sampling period of the arrays below
string[] axes               # the stage's axes, in the order of position
float64[] height            # the grating's height at the probe, one per sample
float64[] position          # true positions (stage units), axis-major: axis i at [i*n, (i+1)*n)
