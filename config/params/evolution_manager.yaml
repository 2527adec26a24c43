# evolution_manager: every parameter with its default, for
#   ros2 run aibo_gait_ros evolution_manager --ros-args --params-file <this file>
# (ros2 param describe shows each one's meaning and range). Written by
# python -m aibo_gait_ros.nodes.parameters config/params from the declarations.
/**/evolution_manager:
  ros__parameters:
    executor: single_threaded
    run_id: ''
    optimizer: paper
    seed: 0
    population_size: 15
    optimizer_options: '{}'
    reevaluation: ''
    robot: ers7
    initial_gait: ''
    seed_from: ''
    robots: ['']
    out_dir: ''
    resume: false
    max_evaluations: 0
    timeout: 120.0
    max_attempts: 5
    status_period: 1.0
    handoff_delay: 1.0
