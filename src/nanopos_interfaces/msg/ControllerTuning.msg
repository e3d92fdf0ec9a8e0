# A tuning the controller node computed, accepted (the rig applies it) or refused.
std_msgs/Header header
uint64 block                # the block whose estimate produced this tuning
string scheme               # irc, notch, anf, ppf, pi2, open_loop
bool accepted
string reason               # why it was refused, or what triggered it
string[] names              # gain names, e.g. k_d, d, k_t
float64[] values            # gain values, same order as names
ParameterEstimate estimate  # the estimate it came from
