# A transition of the safety layer (thesis Fig. 5), published on the tick it happens.
uint8 KIND_STARTED=0              # the first tick: the mode the layer starts in
uint8 KIND_COLLISION_DETECTED=1   # a tank left its bounds (monitoring: it would have reacted)
uint8 KIND_DRAIN_STARTED=2        # tanks decoupled, kinetic energy being drained
uint8 KIND_COMPLIANT=3            # kinetic energy below the threshold: zero command

uint64 seq                     # the RobotState tick it happened on
int64 time                     # [ns] that state's robot time
int64 task_time                # [ns] time since the task started
uint8 kind                     # KIND_*
uint8 mode                     # TankState's MODE_* after the transition
bool[7] joints                 # the joints whose tank is outside its bounds
float64[7] energy              # [J] the tanks' energy
float64 kinetic_energy         # [J] 1/2 dq^T M(q) dq
string plan_hash               # the plan being run (control.energy_budget.plan_content_hash)
string task_hash               # its task's content hash
