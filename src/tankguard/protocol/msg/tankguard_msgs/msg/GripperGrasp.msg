# Request of the gripper's grasp, as franka::Gripper::grasp: close at speed until an object is
# held with force; success only if the grasped width is in [width - epsilon_inner,
# width + epsilon_outer].
float64 width           # [m] expected width of the object
float64 speed           # [m/s] closing speed, > 0
float64 force           # [N] grasping force, 0 .. the hand's limit
float64 epsilon_inner   # [m] tolerance below width
float64 epsilon_outer   # [m] tolerance above width
