"""ROS 2 nodes: one Node subclass per module, ``main(args=None)`` is its executable.

A node file declares its parameters (:mod:`.parameters`), converts messages
(:mod:`aibo_gait_ros.conversions`) and calls the core; :mod:`.common` and :mod:`.startup` hold
what the nodes share. This package's ``__init__`` imports no rclpy, so that the learn
application can read :data:`EXECUTORS` without starting ROS.
"""

#: the rclpy executors a node can spin on (every node's ``executor`` parameter)
EXECUTORS = ('single_threaded', 'events')
