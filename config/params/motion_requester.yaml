# motion_requester: every parameter with its default, for
#   ros2 run aibo_gait_ros motion_requester --ros-args --params-file <this file>
# (ros2 param describe shows each one's meaning and range). Written by
# python -m aibo_gait_ros.nodes.parameters config/params from the declarations.
/**/motion_requester:
  ros__parameters:
    executor: single_threaded
    scenario: forward
    robot: ers7
    speed: 0.0
    request: [0.0, 0.0, 0.0]
    rate: 25.0
    seed: 0
