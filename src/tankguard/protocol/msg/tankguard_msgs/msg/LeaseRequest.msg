# A controller asks for the robot (srv/claim): who it is, which is also the last chunk of the
# liveliness token it holds under tankguard/<robot>/lease/, whose end ends the lease.
string holder
