# The simulator's truth about the task's world, for evaluation only: a controller never reads it.
uint64 seq                  # the RobotState tick it belongs to
int64 time                  # [ns]
float64 spring_compression  # [m] the spring plate's displacement from rest (down is positive)
float64[3] peg_position     # [m] the peg's centre in the base frame
float64[4] peg_quat_wxyz    # the peg's orientation in the base frame
float64[3] peg_in_tcp       # [m] the peg's centre in the TCP frame (its drift is slip)
