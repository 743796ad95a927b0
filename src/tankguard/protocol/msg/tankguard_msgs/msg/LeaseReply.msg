# The robot's answer to a claim.
bool success
string error      # the error's name and who holds the robot; empty on success
string lease      # the lease, hex: attach its bytes to every command and query; empty on refusal
