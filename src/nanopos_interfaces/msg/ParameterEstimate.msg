# The estimator's answer to one sensor block.
std_msgs/Header header      # stamp: simulation time at the end of the block
uint64 block                # the sensor block this answers
uint8 mode                  # the SupervisorMode.mode of that block
string method               # algebraic, vff_rls, ff_rls, rls
bool converged              # true only when an estimate was accepted in this block
float64 omega_n_rad_s
float64 sigma
float64 zeta
float64 convergence_ratio   # S/|Z| of the criterion (algebraic) or its analogue
float64 operation_time_s    # time from the window start to acceptance
uint32 restarts             # re-initiations since the node started
float64 forgetting_factor   # RLS family; 1.0 where it does not apply
string reason               # why the estimator re-initiated or refused, empty otherwise
