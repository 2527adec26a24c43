# The walking engine's step clock for consecutive frames (each field of StepPhase, per frame):
# the frames of the joint-command batch it answers a sensor batch with. header.stamp is the
# first frame's stamp.
std_msgs/Header header
builtin_interfaces/Time[] stamps
# Id of the gait parameter set active in each frame.
string[] gait_ids
uint32[] step_index
float64[] phase
bool[] step_start
# The request as asked and after the engine's limits, per frame: x, y (m/s), theta (rad/s).
float64[] requested
float64[] executed
