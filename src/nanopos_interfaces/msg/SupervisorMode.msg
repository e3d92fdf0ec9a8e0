# The supervisor's choice of operating mode (POEDM, seed 001 Algorithm 1).
uint8 CLOSED_LOOP=0
uint8 OPEN_LOOP_IDENTIFICATION=1
std_msgs/Header header
uint64 block                # the sensor block this answers
uint8 mode
float64 closed_loop_observer   # L_c
float64 open_loop_observer     # L_o
float64 identification_std_v   # standard deviation of the identification noise r2
string reason
