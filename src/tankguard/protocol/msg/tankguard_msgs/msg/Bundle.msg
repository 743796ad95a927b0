# Messages of the key it is published on, sent together: a stream nothing waits for at 1 kHz
# (the sim's truth), batched so that its subscribers wake once a bundle, not once a tick.
# The recorder writes each message on that key, bytes unchanged, at its own log time.
string type_name    # the messages' type, e.g. tankguard_msgs/msg/SimGroundTruth
int64[] log_times   # [ns] wall-clock time each message was made, one per message
uint32[] sizes      # [bytes] each message's CDR, one per message
uint8[] payloads    # the messages' CDR, one after another
