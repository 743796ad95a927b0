# A torque command for one tick, as franka::Torques: without gravity and friction.
uint64 seq          # sequence number of the RobotState this command answers
float64[7] tau_d    # [N m] desired joint torques
