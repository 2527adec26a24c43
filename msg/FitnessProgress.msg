# How far the fitness assessor has got (the walking engine's hold in accelerated learning).
# header.stamp: sim time up to which every report is out: a report published later carries a
# later stamp. Published every progress_period s of sim time and with every report.
std_msgs/Header header
# The newest report published so far: its gait id ('' before the first) and stamp, so that a
# reader of this topic alone cannot see the frontier pass a report it has not heard of.
string last_report_gait_id
builtin_interfaces/Time last_report_stamp
