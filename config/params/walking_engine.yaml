# walking_engine: every parameter with its default, for
#   ros2 run aibo_gait_ros walking_engine --ros-args --params-file <this file>
# (ros2 param describe shows each one's meaning and range). Written by
# python -m aibo_gait_ros.nodes.parameters config/params from the declarations.
/**/walking_engine:
  ros__parameters:
    executor: single_threaded
    robot: ers7
    gait_file: ''
    gait_table: ''
    clock_mode: accelerated
    pace: sensor_batch
    cmd_vel_timeout: 0.0
    wait_for_gait: false
    wait_for_cmd_vel: false
    hold_for_next_gait: false
    handoff_delay: 1.0
    hold_timeout: 4.0
    batch_frames: 4
    lookahead: 1
    publish_frames: false
    start_time: 0.0
    stamp_horizon: 5.0
    wait_for_readers: ['']
