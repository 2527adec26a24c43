# An edge of the robot's back switch, published once per edge by the sensor bridge (topic
# back_switch/edge), before it calls fitness_assessor/pause for it.
# header.stamp: the stamp of the sensor frame whose back switch first reads the new state — the
# same stamp as that frame's joint_states and imu (sim time in accelerated mode). A pause takes
# effect at this stamp, not when the service call arrives.
std_msgs/Header header
bool pressed
