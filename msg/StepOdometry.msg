# Proprioceptive odometry of one complete step phase.
std_msgs/Header header
string gait_id
uint32 step_index
# Step duration T, s.
float64 duration
# False if the step cannot be measured; reason says why.
bool valid
string reason
# Paper eqs. (1) + (6)-(8), m/s and rad/s.
geometry_msgs/Twist measured
# Paper eqs. (12) + (6)-(8), swing-compensated.
geometry_msgs/Twist measured_swing
# The exact variant (DESIGN.md §3 note): each stance foot's displacement over its own
# contact time, rigid-body least squares over both feet; what `odom` integrates.
geometry_msgs/Twist measured_exact
# Not the paper's: the body's (x, y) speed from the front legs' cowling contact, each forearm
# gated by its diagonal hind paw's switch (core/forearm_odometry.py); angular.z NaN. NaN where
# the front legs' angles are missing.
geometry_msgs/Twist measured_forearm
# Not the paper's: the rigid-body motion that best explains both hind stance paws and the
# forearm contacts together (core.odometry.rigid_motion over four points); NaN where the front
# legs' angles are missing. The odometry choice `rigid`.
geometry_msgs/Twist measured_rigid
# The request as asked, averaged over the step's frames.
geometry_msgs/Twist requested
# The request after the engine's limits, averaged likewise (forward odometry).
geometry_msgs/Twist executed
# Fraction of the step each hind foot was on the ground (left, right).
float64[] contact_fraction
