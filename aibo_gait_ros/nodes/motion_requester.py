"""The motion requester: asks the walking engine for motion according to a scenario."""
from __future__ import annotations

import sys

import numpy as np
from geometry_msgs.msg import Twist
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node

from aibo_gait_ros.conversions import array_to_twist
from aibo_gait_ros.core.requests import SCENARIOS, ScenarioError, make_scenario
from aibo_gait_ros.nodes._common import run_node


class MotionRequester(Node):
    """Publishes the requested motion of a scenario at a fixed rate.

    Parameters:
        executor (str, 'single_threaded'): ``events`` spins the node on rclpy's
            EventsExecutor (nodes/_common.py; the learn graph's choice).
        scenario (str, 'forward'): one of ``forward``, ``backward`` (as fast as possible:
            more than any gait can do, so fitness measures the shortfall), ``fixed``.
        robot (str, 'ers7'): selects the "as fast as possible" speed (0.6 / 0.45 m/s).
        speed (float, 0.0): overrides that speed when > 0, m/s.
        request (float[3], [0, 0, 0]): the constant request of ``fixed`` (m/s, m/s, rad/s).
        rate (float, 25.0): publishing rate, Hz (node clock, so sim time when use_sim_time).
        seed (int, 0): seeds scenarios that draw random requests.

    Publishes:
        cmd_vel (geometry_msgs/Twist): linear.x, linear.y (m/s), angular.z (rad/s).
    """

    def __init__(self, **kw) -> None:
        super().__init__('motion_requester', **kw)
        self._scenario_name = self.declare_parameter('scenario', 'forward').value
        self._robot = self.declare_parameter('robot', 'ers7').value
        self._speed = float(self.declare_parameter('speed', 0.0).value)
        self._request = list(self.declare_parameter('request', [0.0, 0.0, 0.0]).value)
        rate = float(self.declare_parameter('rate', 25.0).value)
        self._seed = int(self.declare_parameter('seed', 0).value)
        if not rate > 0:
            raise ScenarioError(f'rate must be > 0 Hz, got {rate}')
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
