# fitness_assessor: every parameter with its default, for
#   ros2 run aibo_gait_ros fitness_assessor --ros-args --params-file <this file>
# (ros2 param describe shows each one's meaning and range). Written by
# python -m aibo_gait_ros.nodes.parameters config/params from the declarations.
/**/fitness_assessor:
  ros__parameters:
    executor: single_threaded
    input: batch
    robot: ers7
    alpha: 0.1
    beta: 20.0
    gamma: 0.1
    phi: 9.0
    transition: 2.0
    assess: 3.0
    fitness_odometry: swing_forearm
    min_linear: 0.05
    min_angular: 0.3
    count_contact_invalid: true
    result_wait: 3.0
    fall_tilt_deg: 60.0
    fall_time: 1.0
    sensor_timeout: 2.0
    poll_period: 0.1
    edge_wait: 0.5
    unconfirmed_pause: 30.0
    queue_depth: 1000
    progress_period: 0.1
    stamp_horizon: 5.0
    wait_for_readers: ['']
    gate_timeout: 0.0
