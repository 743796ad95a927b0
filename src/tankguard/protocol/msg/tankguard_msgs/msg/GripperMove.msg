# Request of the gripper's move: open or close to a width at a speed, as franka::Gripper::move.
float64 width   # [m] target width, 0 .. max_width
float64 speed   # [m/s] closing or opening speed, > 0
