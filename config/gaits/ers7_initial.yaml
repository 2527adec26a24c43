# ERS-7 starting gait: a hand-tuned set, as the paper's ERS-7 runs started from a hand-tuned walk
# (Roefer 2004, section 4.2). Where its values come from: the ERS-210 Table 1 "Initial Value" set
# (the GermanTeam 2003 hand-tuned gait with the hind feet moved forward), hand-tuned on the
# simulated ERS-7 with the walking engine of aibo_gait_ros/core/engine.py: step size 76 -> 100 mm
# (the ERS-7 is stronger; with 0.64 s steps the simulated ERS-7 walked 0.17 m/s at 76 mm,
# 0.195 m/s at 100 mm; shorter 0.52 s steps or higher hind steps were not faster, see
# docs/engine.md). Everything else is Table 1's initial set. Units: config/gait_parameters.yaml.
# The three omni-directional parameters are neutral defaults.
gait_id: ers7_initial
robot: ers7
parameters:
  front_z_offset: 76.85
  front_y_offset: 78.1
  front_x_offset: 55.88
  front_step_height: 5.0
  front_tilt: -0.25
  front_ground_phase: 0.5
  front_lift_phase: 0.06
  front_lowering_phase: 0.06
  rear_z_offset: 108.72
  rear_y_offset: 76.95
  rear_x_offset: -45.216
  rear_step_height: 24.0
  rear_tilt: 0.05
  rear_ground_phase: 0.5
  rear_lift_phase: 0.06
  rear_lowering_phase: 0.06
  step_size: 100.0                # hand-tuned (Table 1 initial: 76.0)
  step_duration: 0.64
  rear_front_x_speed_ratio: 1.1
  rear_phase_shift: 0.0
  body_shift_x_ratio: 0.0
  body_shift_y_ratio: 0.0
  body_shift_phase_offset: 0.0
  sideways_step_size: 40.0        # neutral default
  rotation_step_size: 0.3         # neutral default
  rear_front_y_speed_ratio: 1.0   # neutral default
