# The robot refused a command (malformed, non-finite, wrong size, stale): it has stopped safely.
uint64 seq        # the sequence number the command carried, or of the tick it arrived in
int64 time        # [ns] robot time of the refusal
string error      # the error's class name, e.g. NonFiniteCommandError
string detail     # what was wrong and what was expected
