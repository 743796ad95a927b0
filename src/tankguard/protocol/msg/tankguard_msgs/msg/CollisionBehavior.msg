# Request of set_collision_behavior, libfranka's four-argument form.
float64[7] lower_torque_thresholds  # [N m] contact above this
float64[7] upper_torque_thresholds  # [N m] collision (reflex) above this
float64[6] lower_force_thresholds   # [N, N m] contact above this
float64[6] upper_force_thresholds   # [N, N m] collision (reflex) above this
