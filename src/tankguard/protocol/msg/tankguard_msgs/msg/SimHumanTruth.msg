# The simulator's truth about a human body part in the scene, for evaluation only: a controller
# never reads it.
uint64 seq                  # the RobotState tick it belongs to
int64 time                  # [ns]
bool present                # the body part has entered the scene (before: parked out of reach)
float64[3] position         # [m] the body part's contact pad's centre, base frame
float64 radius              # [m] the pad's (a sphere)
bool in_contact             # anything (robot or held object) touches the body part
int64 onset_time            # [ns] the first tick of contact; -1 before any contact
float64[3] contact_force    # [N] the force on the body part, base frame
float64 compression         # [m] of the body part's contact spring (its stiffness K)
float64 energy_transferred  # [J] work done deforming the body part since the run started
