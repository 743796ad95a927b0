# One tick of the robot, with libfranka's franka::RobotState field names lower-cased.
# Matrices are 4x4 homogeneous transforms stored column-major, as in libfranka.

uint8 ROBOT_MODE_OTHER=0
uint8 ROBOT_MODE_IDLE=1
uint8 ROBOT_MODE_MOVE=2
uint8 ROBOT_MODE_GUIDING=3
uint8 ROBOT_MODE_REFLEX=4
uint8 ROBOT_MODE_USER_STOPPED=5
uint8 ROBOT_MODE_AUTOMATIC_ERROR_RECOVERY=6

uint64 seq                       # tick sequence number; a TorqueCommand answers it
int64 time                       # [ns] robot time since the server started
float64[16] o_t_ee               # measured end-effector pose in the base frame
float64[16] o_t_ee_d             # last desired end-effector pose
float64[16] f_t_ee               # flange to end effector
float64[16] ee_t_k               # end effector to stiffness frame
float64 m_ee                     # [kg] configured end-effector mass
float64 m_load                   # [kg] configured payload
float64 m_total                  # [kg] m_ee + m_load
float64[7] q                     # [rad] measured joint positions
float64[7] q_d                   # [rad] desired joint positions (the last measured q in torque control)
float64[7] dq                    # [rad/s] measured joint velocities
float64[7] dq_d                  # [rad/s] desired joint velocities
float64[7] ddq_d                 # [rad/s^2] desired joint accelerations
float64[7] theta                 # [rad] motor positions
float64[7] dtheta                # [rad/s] motor velocities
float64[7] tau_j                 # [N m] measured link-side joint torques
float64[7] tau_j_d               # [N m] desired torques without gravity (the applied command)
float64[7] dtau_j                # [N m/s] derivative of measured joint torques
float64[7] tau_ext_hat_filtered  # [N m] filtered external torque estimate
float64[6] o_f_ext_hat_k         # [N, N m] external wrench on the stiffness frame, base frame
float64[6] k_f_ext_hat_k         # [N, N m] external wrench on the stiffness frame, stiffness frame
float64[7] joint_contact         # 1 where the lower torque threshold is exceeded
float64[7] joint_collision       # 1 where the upper torque threshold was exceeded (latched)
float64[6] cartesian_contact     # 1 where the lower force threshold is exceeded
float64[6] cartesian_collision   # 1 where the upper force threshold was exceeded (latched)
Errors current_errors
Errors last_motion_errors
float64 control_command_success_rate  # fraction of the last 100 commands that arrived in time
uint8 robot_mode
