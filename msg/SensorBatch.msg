# Consecutive 8 ms sensor frames of one robot, as the robot delivers them (OPEN-R sends a sensor
# vector of four frames every 32 ms). Arrays are frame-major: frame k's joint angles are
# positions[k * len(joint_names) : (k + 1) * len(joint_names)]. SI units, REP-103 body frame.
# header.stamp is the last frame's stamp; header.frame_id the body frame (base_link).
std_msgs/Header header
# Each frame's stamp (sim time in accelerated mode).
builtin_interfaces/Time[] stamps
# Joint names (<leg>_<joint>) and the measured angles, rad: frames x joints.
string[] joint_names
float64[] positions
# Paw switch names (lf rf lh rh) and their readings: frames x paws.
string[] paw_names
bool[] paw_contacts
# Accelerometer, specific force in the body frame, m/s^2: frames x 3 (x, y, z).
float64[] accelerations
# The back switch, per frame (true while pressed).
bool[] back_switch
# Ground truth of a simulated robot, for evaluation only (empty otherwise): per frame the trunk
# position x y z (m, frame "field") and orientation w x y z, and its twist vx vy (m/s, in the
# heading frame) and wz (rad/s). frames x 7 and frames x 3.
float64[] truth_pose
float64[] truth_twist
