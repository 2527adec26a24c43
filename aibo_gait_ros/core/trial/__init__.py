"""One gait on the simulator without ROS: the whole node graph's pipeline in one loop
(:mod:`.walk`, ``aibo-gait evaluate``), traces of it (:mod:`.trace`), and the odometry's
calibration walks against ground truth (:mod:`.calibration`, ``aibo-gait calibrate-odometry``)."""
