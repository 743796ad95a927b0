# Reply of a robot-server query.
bool success
string error   # the error's name and what was valid; empty on success
