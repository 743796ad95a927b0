# The hand's state, as franka::GripperState (published at a steady rate).
int64 time          # [ns] robot time
float64 width       # [m] current finger width
float64 max_width   # [m] maximum width, as found by homing
bool is_grasped     # an object is held within the epsilons of the last grasp
