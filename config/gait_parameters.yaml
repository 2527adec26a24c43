# The gait-parameter schema: the 26 parameters of Roefer (RoboCup 2004), Table 1 and section 4.
# The one place where each parameter's unit, bounds, mutation radius and meaning live.
#
# Units are the paper's (Table 1 is written in them): mm, s, rad, and dimensionless
# ratios / phases (fractions of one step). Topics use SI (REP-103); the walking engine
# converts at its boundary.
#
# Frames: the body frame of REP-103 (x forward, y left, z up), origin at the body centre,
# midway between the four shoulder/hip joints. Offsets name the neutral (middle) position
# of a foot's locus; y is the lateral distance from the centre line (positive for both
# sides; the engine mirrors it), z the height of the shoulder/hip joint above the locus'
# ground line.
#
# Bounds admit every Table 1 value (initial and best) with margin for the evolution;
# the radius is the half-width of eq. (9)'s uniform mutation, chosen as roughly 5-10 % of
# a parameter's range ("a reasonable size with respect to the possible range", paper
# section 3). Phases: air phase = 1 - ground - lift - lowering; a negative lift or lowering
# phase (Table 1 best: rear lowering -0.02) lets the foot touch down before the air phase
# would end: see aibo_gait_ros/core/engine.py.
#
# The body-shift ratios are ratios of BODY_SHIFT_REFERENCE_MM below (10 mm): a ratio of
# 1.12 sways the body 11.2 mm to and fro along x, synchronous to the step.
schema_version: 1
body_shift_reference_mm: 10.0
parameters:
  # --- front locus -----------------------------------------------------------------
  - {name: front_z_offset,        unit: mm,    lower: 40.0,   upper: 120.0, radius: 5.0,
     meaning: "height of the shoulder joint above the front locus' ground line"}
  - {name: front_y_offset,        unit: mm,    lower: 40.0,   upper: 110.0, radius: 4.0,
     meaning: "lateral distance of the front locus centre from the body centre line"}
  - {name: front_x_offset,        unit: mm,    lower: 10.0,   upper: 110.0, radius: 4.0,
     meaning: "forward distance of the front locus centre from its shoulder joint (walking frame)"}
  - {name: front_step_height,     unit: mm,    lower: 0.0,    upper: 40.0,  radius: 2.0,
     meaning: "lift of a front foot above the ground line during its air phase"}
  - {name: front_tilt,            unit: rad,   lower: -1.0,   upper: 1.0,   radius: 0.08,
     meaning: "inclination of the front locus plane about the lateral axis (nose-down positive x-z tilt)"}
  - {name: front_ground_phase,    unit: ratio, lower: 0.2,    upper: 0.9,   radius: 0.04,
     meaning: "fraction of a step a front foot spends on the ground, moving backwards"}
  - {name: front_lift_phase,      unit: ratio, lower: -0.1,   upper: 0.3,   radius: 0.02,
     meaning: "fraction of a step a front foot waits at the rear end of the locus before the air phase"}
  - {name: front_lowering_phase,  unit: ratio, lower: -0.1,   upper: 0.3,   radius: 0.02,
     meaning: "fraction of a step a front foot waits at the front end before the ground phase"}
  # --- rear locus ------------------------------------------------------------------
  - {name: rear_z_offset,         unit: mm,    lower: 70.0,   upper: 150.0, radius: 5.0,
     meaning: "height of the hip joint above the rear locus' ground line"}
  - {name: rear_y_offset,         unit: mm,    lower: 40.0,   upper: 110.0, radius: 4.0,
     meaning: "lateral distance of the rear locus centre from the body centre line"}
  - {name: rear_x_offset,         unit: mm,    lower: -110.0, upper: 0.0,   radius: 4.0,
     meaning: "forward distance of the rear locus centre from its hip joint (negative: behind it)"}
  - {name: rear_step_height,      unit: mm,    lower: 0.0,    upper: 50.0,  radius: 2.5,
     meaning: "lift of a hind foot above the ground line during its air phase"}
  - {name: rear_tilt,             unit: rad,   lower: -1.0,   upper: 1.0,   radius: 0.08,
     meaning: "inclination of the rear locus plane about the lateral axis"}
  - {name: rear_ground_phase,     unit: ratio, lower: 0.2,    upper: 0.9,   radius: 0.04,
     meaning: "fraction of a step a hind foot spends on the ground, moving backwards"}
  - {name: rear_lift_phase,       unit: ratio, lower: -0.1,   upper: 0.3,   radius: 0.02,
     meaning: "fraction of a step a hind foot waits at the rear end of the locus before the air phase"}
  - {name: rear_lowering_phase,   unit: ratio, lower: -0.1,   upper: 0.3,   radius: 0.02,
     meaning: "fraction of a step a hind foot waits at the front end before the ground phase"}
  # --- step ------------------------------------------------------------------------
  - {name: step_size,             unit: mm,    lower: 10.0,   upper: 160.0, radius: 6.0,
     meaning: "largest stroke of a foot along x during its ground phase (caps the forward request)"}
  - {name: step_duration,         unit: s,     lower: 0.24,   upper: 1.2,   radius: 0.03,
     meaning: "duration of one whole step cycle"}
  # --- rear to front ---------------------------------------------------------------
  - {name: rear_front_x_speed_ratio, unit: ratio, lower: 0.5, upper: 1.5,   radius: 0.04,
     meaning: "scales the hind feet's x stroke relative to the front feet's"}
  - {name: rear_phase_shift,      unit: ratio, lower: -0.25,  upper: 0.25,  radius: 0.015,
     meaning: "delay of the hind legs' step cycle against the front legs', fraction of a step"}
  # --- body shift ------------------------------------------------------------------
  - {name: body_shift_x_ratio,    unit: ratio of body_shift_reference_mm, lower: -3.0, upper: 3.0, radius: 0.15,
     meaning: "amplitude of the body's sway along x, synchronous to the step"}
  - {name: body_shift_y_ratio,    unit: ratio of body_shift_reference_mm, lower: -3.0, upper: 3.0, radius: 0.15,
     meaning: "amplitude of the body's sway along y, synchronous to the step"}
  - {name: body_shift_phase_offset, unit: ratio, lower: -0.5, upper: 1.0,   radius: 0.04,
     meaning: "phase of the body sway relative to the step cycle, fraction of a step"}
  # --- omni-directional (not in Table 1; evolved in the ERS-7 experiments) -----------
  - {name: sideways_step_size,    unit: mm,    lower: 0.0,    upper: 120.0, radius: 5.0,
     meaning: "largest stroke of a foot along y during its ground phase (caps the sideways request)"}
  - {name: rotation_step_size,    unit: rad,   lower: 0.0,    upper: 1.2,   radius: 0.05,
     meaning: "largest turn of the body per step (caps the rotation request)"}
  - {name: rear_front_y_speed_ratio, unit: ratio, lower: 0.5, upper: 1.5,   radius: 0.04,
     meaning: "scales the hind feet's y stroke relative to the front feet's"}
