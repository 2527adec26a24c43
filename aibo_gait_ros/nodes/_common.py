"""What every node's ``main`` shares: init, spin, clean shutdown, one-line errors.

Every node started through :func:`run_node` has one more parameter, ``executor`` (str,
``single_threaded``): ``single_threaded`` spins it with rclpy's SingleThreadedExecutor;
``events`` with ``rclpy.experimental.EventsExecutor``, whose per-message cost is a fraction of
it (the executor loop runs in C++). The EventsExecutor's ``spin()`` fires no timer with these
wheels, so it is spun with ``spin_once`` in a loop, which fires them (steady and sim time).
"""
from __future__ import annotations

import os
import sys
from typing import Callable, Sequence

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from aibo_gait_ros.core.errors import AiboGaitError


EXECUTORS = ('single_threaded', 'events')


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None, *,
             executor_factory: Callable[[], object] | None = None) -> int:
    """Create the node, spin it until Ctrl-C / shutdown, clean up (STYLE.md, Jazzy idiom).

    The executor is ``executor_factory()`` if given, else the one the node's ``executor``
    parameter names.

    A configuration error (:class:`AiboGaitError`) ends the process with a one-line reason
    and exit code 2 instead of a traceback.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        kind = (node.get_parameter('executor') if node.has_parameter('executor')
                else node.declare_parameter('executor', EXECUTORS[0])).value
        if kind not in EXECUTORS:
            raise AiboGaitError(f'executor must be one of {EXECUTORS}, got {kind!r}')
        if executor_factory is not None:
            executor = executor_factory()
        elif kind == 'events':
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor()
        else:
            executor = SingleThreadedExecutor()
        executor.add_node(node)
        if kind == 'events' and executor_factory is None:
            context = node.context
            while context.ok():
                executor.spin_once(timeout_sec=1.0)
        else:
            executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except AiboGaitError as exc:
        name = node.get_name() if node is not None else 'node'
        print(f'{name}: {exc}', file=sys.stderr)
        return 2
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def reliable_qos(depth: int):
    """Reliable, volatile QoS with the given depth (odometry/fitness inputs: DESIGN §2)."""
    from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
    return QoSProfile(depth=depth, history=QoSHistoryPolicy.KEEP_LAST,
                      reliability=QoSReliabilityPolicy.RELIABLE,
                      durability=QoSDurabilityPolicy.VOLATILE)
