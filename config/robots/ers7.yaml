# Sony ERS-7 — geometry, masses, servos and sensors of the simulated robot.
# Units: lengths in mm, angles in degrees, masses in kg, forces in N, torques in N·m, times in s
# (converted to SI by aibo_gait_ros.core.robot.load_robot). Every number carries its source:
#   [TK]  Tekkotsu, touretzkyds/Tekkotsu project/ms/config/ERS-7.kin (DH chains, joint limits)
#   [RS]  rUNSWift 2005, anorth/runswift-2005 robot/share/RobotDef.h and
#         robot/actuatorControl/legsGeometry.cc (from Sony's ERS-7 model information)
#   [SONY] Sony ERS-7 model information / product specification (mass 1.65 kg, size 180×317×278 mm)
#   [WB]  the Webots ERS-7 model (cyberbotics/webots AiboErs7.proto, Physics nodes: masses)
#   [EST] an estimate, with the reasoning next to it. These are the numbers to retune with the
#         walking engine (mass distribution, friction, servo gains); keep them here, not in code.
name: ers7
model: Sony ERS-7

geometry:
  # Shoulder (front) / hip (hind) joints at x = ±65 mm, y = ±62.5 mm from the body centre [TK]
  # (rUNSWift's shoulder-to-hip 130 mm [RS] agrees).
  hip_x: 65.0
  hip_y: 62.5
  # Upper leg: rotator and abductor axes meet at the hip point; the knee sits 69.5 mm down the
  # upper leg and 9 mm towards the leg's end of the body (forward for front, backward for hind) [TK][RS].
  upper_leg_length: 69.5
  knee_offset: 9.0
  # Lateral offset of the lower leg (paw centre outward of the hip plane) [TK] (d = 4.7 of the foot frame).
  lateral_offset: 4.7
  # Knee to paw-ball centre, and its angle to the upper leg's line (negative: paw behind the knee
  # for the front legs, in front of it for the hind legs) [TK].
  front_lower_length: 65.434
  front_lower_angle: -4.4088
  hind_lower_length: 67.647
  hind_lower_angle: -11.537
  paw_radius: 13.0          # "Diameter of ball of foot = 26mm" [TK]
  # Front lower-leg cowling: an arc of radius 65 mm [RS FRONT_LEG_COWL_RADIUS] centred 40 mm down
  # the lower leg and 40 mm forward of it, in the lower-leg frame [RS fbCowlCurveCenter]; its most
  # backward point (arc angle 0) is 25 mm behind and 40 mm below the knee [RS fbLegBase, measured].
  cowl_radius: 65.0
  cowl_center_forward: 40.0
  cowl_center_down: 40.0
  # Extent of the arc, in arc angle (0 = most backward point; positive towards the knee) [EST:
  # from the arc geometry, ±38° reaches the knee and the paw; kept a little inside].
  cowl_arc_min: -28.0
  cowl_arc_max: 34.0
  cowl_width: 10.0          # capsule radius of the cowling collision geometry [EST: half the shin width]
  cowl_segments: 6          # capsules along the arc [EST: smooth enough at 6]
  knee_radius: 11.0         # collision sphere at each knee/elbow joint [EST: joint housing ~22 mm]
  # Trunk box in the body frame [EST]: length 180 mm (hip-to-shoulder 130 mm plus 30 mm in front
  # and 20 mm behind [RS SHOULDER_TO_FRONT/REAR]), width 100 mm (between the legs, which sit at
  # ±62.5 mm [TK] with ~20 mm thick upper legs), from 35 mm above to 40 mm below the joint line.
  trunk_length: 180.0
  trunk_front: 95.0          # front face x = 65 + 30 [RS]
  trunk_width: 100.0
  trunk_top: 35.0
  trunk_bottom: -40.0
  # Head held still as a fixed mass: neck tilt joint at (67.5, 0, 19.5) [TK], neck 80 mm [TK][RS];
  # the head's centre of mass sits about at the end of the neck, tilted forward [EST].
  head_position: [115.0, 0.0, 85.0]
  head_radius: 45.0          # [EST: ERS-7 head ~90 mm across]
  tail_position: [-102.0, 0.0, 33.0]   # tail tilt joint [TK]
  tail_radius: 10.0          # [EST]

mass:
  # Total 1.65 kg [SONY]. Split [WB]: the Webots ERS-7 model, cyberbotics/webots
  # projects/robots/sony/aibo/protos/AiboErs7.proto (commit 2fd38a08, R2023b), Physics nodes:
  # body 0.613 + the four hip-joint links J1 0.05 each (they sit at the hips, so they ride with
  # the trunk here) = 0.813; head 0.19 + neck tilt 0.015 + head pan 0.01 + ears 2 × 0.005 =
  # 0.225; tail 0.001 + 0.005; upper leg (J2) 0.073; lower leg with paw (J3) 0.073, its centre
  # of mass 40 mm down the lower leg. Sum 1.628 kg; the 22 g to Sony's 1.65 kg go to the trunk
  # (0.835). Before (an [EST] split 0.95 / 0.20 / 0.02 /
  # 0.08 / 0.04): fitness-validity Spearman 0.59 / 0.74 / 0.53 on 60 perturbations at seeds
  # 0 / 1 / 2, with this split 0.78 / 0.73 / 0.55 (docs/simulator.md, "Mass split").
  trunk: 0.835
  head: 0.225
  tail: 0.006
  upper_leg: 0.073
  lower_leg: 0.073

joints:
  # Software limits, degrees, in the Aibo's own sign conventions (kinematics.py docstring) [TK].
  # Sony's mechanical ranges are a few degrees wider [SONY].
  rotator: [-130.0, 115.0]
  abductor: [-10.0, 88.0]
  knee: [-25.0, 122.0]

servo:
  # PD position servo with a torque limit. No public N·m/rad figures for the Aibo's servos: Sony
  # publishes PID gains only in its internal units. [EST] kp, limit from a prototype on this
  # machine (TOOLCHAIN.md: kp 4 / 0.8 N·m sagged; kp 8–15 N·m/rad with 1.5–3 N·m held a 1.6 kg
  # body); kv gives a ~critically damped leg (lower leg inertia ~1e-4 kg·m²).
  kp: 10.0                   # N·m/rad [EST]
  kv: 0.08                   # N·m·s/rad [EST]
  torque_limit: 2.0          # N·m [EST]
  armature: 0.0004           # kg·m², reflected gear-train inertia [EST: geared micro-servo]
  damping: 0.01              # N·m·s/rad, passive joint friction [EST]
  # Encoder: OPEN-R reports joint angles in micro-radians; the potentiometer behind it resolves
  # about 0.1° [EST]. Noise is Gaussian per reading [EST].
  encoder_resolution: 0.1    # degrees
  encoder_noise: 0.05        # degrees, std

sensors:
  # Paw switches: binary, close at a force threshold with hysteresis; after each change of state
  # the switch bounces (reverses for one frame) with a probability [EST: a mechanical microswitch
  # under a rubber pad needs about 1 N; the ERS-7 reads them every 8 ms frame].
  paw_on_force: 1.0          # N
  paw_off_force: 0.6         # N
  paw_bounce_probability: 0.1
  # Accelerometer in the trunk, 3 axes, ±2 g on the ERS-7 [SONY model information: "acceleration
  # sensor"]; noise std and offset per axis [EST].
  accel_position: [0.0, 0.0, 0.0]   # mm, body frame [EST: the sensor sits in the trunk near its centre]
  accel_noise: 0.08          # m/s², std
  # Output low-pass, first order [EST]: the sensor's bandwidth is not published; a MEMS
  # accelerometer behind an anti-aliasing filter, read once per 8 ms frame, cannot pass much
  # above the 62.5 Hz Nyquist frequency, and the plastic trunk and servo gear backlash damp
  # impacts before they reach it. 30 ms (5.3 Hz cutoff) keeps the step frequency (1.5-3 Hz)
  # and its first harmonics, which is what eq. (14) is meant to see. Measured effect in
  # docs/simulator.md (vibration 9-12 -> 4-7 m/s²).
  accel_time_constant: 0.03   # s
  accel_range: 19.6          # m/s², clipped like the real ±2 g sensor
  back_switch: true          # the ERS-7 has back touch sensors; modelled as a switch

contact:
  # Carpet [EST]: RoboCup field carpet, rubber paws: sliding friction ~0.9; torsional/rolling small.
  friction: [0.9, 0.005, 0.0001]
  # Sliding friction of every other robot part (forearm cowling, knees, shins, trunk, head) on
  # the carpet [EST]: those are smooth hard plastic, not rubber; plastic on a carpet's pile
  # slides at about 0.3-0.5. With one friction 0.9 for everything the knee-walking front
  # forearms braked the robot and the hind paws slid backwards against them (ERS-7 start gait:
  # hind paw slip 0.21 m/s, swing odometry 0.159 of a true 0.273 m/s; step 130/0.52 s: odometry
  # 0.111 of a true 0.409). With 0.4: slip 0.15, odometry 0.271 of 0.286, fast gait 0.243 of
  # 0.407 (docs/simulator.md, "Hind paw slip").
  shell_friction: 0.4
  # Soft contact, time constant 10 ms, damping ratio 1 (carpet pile gives a few mm) [EST; 20 ms
  # lowered vibration only 0.5 m/s² and weakened the scripted backward trot, docs/simulator.md].
  solref: [0.01, 1.0]
  solimp: [0.9, 0.95, 0.001]

faults:
  # ERS-7 overload power-off: a leg at its torque limit for this long switches the robot off [EST:
  # the ERS-7 shuts down after roughly a second of jammed joint].
  overload_time: 1.0
  power_off_time: 5.0
