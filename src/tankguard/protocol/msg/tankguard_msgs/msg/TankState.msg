# The safety layer's energy tanks for one tick (thesis eqs. 27-32), one entry per joint.
uint8 MODE_MONITORING=0   # reaction disabled: tanks computed and published only
uint8 MODE_COUPLED=1      # tanks coupled to the actuators, command tau_c
uint8 MODE_DRAINING=2     # a tank left its bounds: decoupled, tau = -b_drain dq
uint8 MODE_COMPLIANT=3    # kinetic energy drained: zero command (gravity by the robot)

uint64 seq                     # the RobotState tick it answers
int64 time                     # [ns] that state's robot time
int64 task_time                # [ns] time since the task started (the controller's first tick)
uint8 mode                     # MODE_*
bool coupled                   # tanks coupled (u, U as eqs. 29, 32) or decoupled (u = U = 0)
float64[7] energy              # [J] tank energy H_j = d_j^2 / 2
float64[7] lower               # [J] lower bound (a tank below it is a detected collision)
float64[7] upper               # [J] upper bound
float64[7] injected_power      # [W] U_j d_j, the budget's power this tick
float64[7] drawn_power         # [W] tau_c,j dq_j, drawn by the tank-routed command
float64 kinetic_energy         # [J] 1/2 dq^T M(q) dq of the arm
