# The simulator's truth about contact, for evaluation only: a controller never reads it.
uint64 seq                 # the RobotState tick it belongs to
int64 time                 # [ns]
float64[7] tau_ext         # [N m] true external joint torques, J^T f over every contact on the robot
float64[3] f_ext_tcp       # [N] true force on the hand and fingers, base frame
uint32 n_contacts          # contacts touching the robot
