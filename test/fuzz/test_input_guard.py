"""nodes.common.InputGuard: a subscription callback that raises on its message costs the node
that message, not its life. rclpy's own /clock callback raises ValueError on a negative
stamp: without the guard the first such message ended every node with use_sim_time."""
from __future__ import annotations

import pytest


@pytest.mark.parametrize('executor', ['single_threaded', 'events'])
def test_a_negative_clock_is_dropped_with_one_line_and_the_node_goes_on(ros, start_node,
                                                                        executor):
    """motion_requester on sim time gets /clock at -5 s among valid ones: it stays up, logs one
    warning line naming the topic and rclpy's reason, and its timer still publishes cmd_vel on
    the valid clock after it."""
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Twist
    from rosgraph_msgs.msg import Clock
    proc = start_node('motion_requester', ros_args=['-p', 'use_sim_time:=true',
                                                    '-p', f'executor:={executor}'])
    n = ros.node('clock_driver')
    pub = n.create_publisher(Clock, '/clock', 10)
    got: list = []
    n.create_subscription(Twist, 'cmd_vel', got.append, 10)
    assert ros.spin_until(lambda: pub.get_subscription_count() > 0, 20.0), proc.output()

    def run(t0: float, seconds: float) -> float:
        t = t0
        while t < t0 + seconds:
            t += 0.02
            pub.publish(Clock(clock=Time(sec=int(t), nanosec=int(round(t % 1 * 1e9)))))
            ros.spin_for(0.005)
        return t
    t = run(10.0, 0.5)
    assert ros.spin_until(lambda: len(got) > 0, 5.0), proc.output()
    pub.publish(Clock(clock=Time(sec=-5, nanosec=0)))
    ros.spin_for(0.2)
    before = len(got)
    run(t, 1.0)                         # 1 s of sim time: 25 ticks of the 25 Hz timer
    assert ros.spin_until(lambda: len(got) >= before + 20, 5.0), proc.output()
    assert proc.alive(), proc.output()
    out = proc.output()
    warnings = [ln for ln in out.splitlines() if 'dropped a message' in ln]
    assert warnings == [ln for ln in warnings if '/clock: dropped a message: ValueError: '
                        'Seconds value must not be negative' in ln] and len(warnings) == 1, out
    assert 'Traceback' not in out and 'FATAL' not in out, out
