"""The motion requester: asks the walking engine for motion according to a scenario."""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from aibo_gait_ros.conversions import array_to_twist
from aibo_gait_ros.core.requests import SCENARIOS, ScenarioError, make_scenario
from aibo_gait_ros.core.robot.config import ROBOT_NAMES
from aibo_gait_ros.nodes.common import EXECUTOR, run_node
from aibo_gait_ros.nodes.parameters import Param, declare, documented

PARAMETERS = (
    EXECUTOR,
    Param('scenario', 'forward',
          'forward, backward (as fast as possible: more than any gait can do, so the fitness '
          'measures the shortfall), or fixed (the constant request)', choices=tuple(SCENARIOS)),
    Param('robot', 'ers7', 'selects the "as fast as possible" speed (ers7 0.6 m/s, ers210 '
          '0.45 m/s)', choices=ROBOT_NAMES),
    Param('speed', 0.0, 'm/s; overrides that speed when > 0', 0.0, 10.0),
    Param('request', [0.0, 0.0, 0.0], "the constant request of fixed: m/s, m/s, rad/s"),
    Param('rate', 25.0, 'publishing rate, Hz (node clock, so sim time with use_sim_time)',
          0.01, 1000.0),
    Param('seed', 0, 'seeds scenarios that draw random requests', 0, 2**62),
)


@documented(PARAMETERS)
class MotionRequester(Node):
    """Publishes the requested motion of a scenario at a fixed rate.

    Parameters:
        {PARAMETERS}

    Publishes:
        cmd_vel (geometry_msgs/Twist): linear.x, linear.y (m/s), angular.z (rad/s).
    """

    def __init__(self, **kw) -> None:
        super().__init__('motion_requester', **kw)
        v = declare(self, PARAMETERS)
        self._scenario_name = v['scenario']
        self._robot = v['robot']
        self._speed = float(v['speed'])
        self._request = list(v['request'])
        rate = float(v['rate'])
        self._seed = int(v['seed'])
        self._scenario = self._make()
        self.add_on_set_parameters_callback(self._on_set)
        self._pub = self.create_publisher(Twist, 'cmd_vel', 10)
        self._t0 = None
        self.create_timer(1.0 / rate, self._tick)
        self.get_logger().info(f'scenario {self._scenario.name}: {self._scenario.request(0.0)}')

    def _make(self, **override):
        p = dict(scenario=self._scenario_name, speed=self._speed, request=self._request)
        p.update(override)
        return make_scenario(p['scenario'], robot=self._robot,
                             speed=p['speed'] if p['speed'] > 0 else None,
                             request=tuple(p['request']),
                             rng=np.random.default_rng(self._seed))

    def _on_set(self, params) -> SetParametersResult:
        override = {p.name: p.value for p in params if p.name in ('scenario', 'speed', 'request')}
        if not override:
            return SetParametersResult(successful=True)
        if 'scenario' in override and override['scenario'] not in SCENARIOS:
            return SetParametersResult(successful=False,
                                       reason=f"unknown scenario {override['scenario']!r}")
        try:
            scenario = self._make(**override)
        except ScenarioError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._scenario, self._t0 = scenario, None
        self._scenario_name = scenario.name
        return SetParametersResult(successful=True)

    def _tick(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        if self._t0 is None:
            self._t0 = now
        self._pub.publish(array_to_twist(self._scenario.request(now - self._t0)))


def main(args=None) -> int:
    return run_node(MotionRequester, args)


if __name__ == '__main__':
    sys.exit(main())
