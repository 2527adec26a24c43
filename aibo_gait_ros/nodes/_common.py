"""What every node's ``main`` shares: init, spin, clean shutdown, one-line errors.

Every node started through :func:`run_node` has one more parameter, ``executor`` (str,
``single_threaded``): ``single_threaded`` spins it with rclpy's SingleThreadedExecutor;
``events`` with ``rclpy.experimental.EventsExecutor``, whose per-message cost is a fraction of
it (the executor loop runs in C++). The EventsExecutor's ``spin()`` fires no timer with these
wheels, so it is spun with ``spin_once`` in a loop, which fires them (steady and sim time).
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from functools import partial
from typing import Callable, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from aibo_gait_ros.core.errors import AiboGaitError
from aibo_gait_ros.graph import EXECUTORS


def run_node(factory: Callable[[], Node], args: Sequence[str] | None = None, *,
             executor_factory: Callable[[], object] | None = None) -> int:
    """Create the node, spin it until Ctrl-C / shutdown, clean up (STYLE.md, Jazzy idiom).

    The executor is ``executor_factory()`` if given, else the one the node's ``executor``
    parameter names.

    A configuration error (:class:`AiboGaitError`) ends the process with a one-line reason
    and exit code 2 instead of a traceback.
    """
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    _quiet_sigint()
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
    except RCLError:
        # Ctrl-C shuts the context down from rclpy's signal handler; a SingleThreadedExecutor
        # between two waits then fails to build its next wait set ("the given context is not
        # valid", seen once in the suite): that is the shutdown, not an error. Likewise a
        # publish in the node's constructor after the Ctrl-C (the evolution manager's first
        # status, seen once in the suite: "publisher's context is invalid"; node still None)
        if rclpy.ok():
            raise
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
    exit_reason = getattr(node, 'exit_reason', None)   # exit_node: a callback ended it
    if exit_reason is not None:
        print(exit_reason[1], file=sys.stderr)
        return exit_reason[0]
    return 0


def _quiet_sigint() -> None:
    """SIGINT shuts the node down through rclpy's own handler only (it shuts the context down,
    and the spin ends with ExternalShutdownException), not also as a KeyboardInterrupt raised
    inside whatever callback runs at that moment: the EventsExecutor logs that as ``[FATAL]
    Exception in 'subscriptions' callback:`` with an empty message, which every node of every
    learn run printed when the supervisor stopped it. A handler the program set itself (not
    Python's default) is left alone."""
    if (threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
        signal.signal(signal.SIGINT, lambda signum, frame: None)


class StartGate:
    """A start-up gate: calls ``on_open`` once every named condition holds, then never again.

    Volatile DDS links that match late lose whatever was published before the match. In the
    learn graph's accelerated mode a fast start can end the first assessment window before a
    link is up (session 3: a first-window step result lost when ``step_odometry`` matched
    late). So the graph opens in order: the odometry estimator and the fitness assessor
    subscribe to ``step_phase`` only once their other inputs have delivered and their outputs
    have their readers, and the walking engine answers no frame — sim time does not start —
    until its ``step_phase`` writer has matched both. Conditions are polled on the steady
    clock; unmet ones are named in a warning every ``warn_every`` s.

    ``give_up_after`` (s, 0: never) ends the process when the gate is still shut then, with a
    one-line reason and exit code 3 (:func:`run_node`), so that a supervisor starts it anew.
    Why: Fast DDS's shared-memory transport sometimes never delivers to a subscriber
    restarted after its predecessor was killed with SIGKILL (eProsima/Fast-DDS #5053, #2811,
    open upstream). Seen once in the suite: a fitness assessor restarted by ``aibo-gait
    learn`` waited 345 s for an imu sample while the bridge published 64 480 frames. A new
    process, a new participant, is the way out.
    """

    def __init__(self, node: Node, conditions: dict[str, Callable[[], bool]],
                 on_open: Callable[[], None] | None = None, *, period: float = 0.01,
                 warn_every: float = 5.0, give_up_after: float = 0.0) -> None:
        from rclpy.clock import Clock, ClockType
        self._node = node
        self._conditions = dict(conditions)
        self._on_open = on_open
        self._clock = Clock(clock_type=ClockType.STEADY_TIME)
        self._since = self._now()
        self._warned = self._since
        self._warn_every = warn_every
        self._give_up_after = give_up_after
        self.is_open = False
        self._timer = node.create_timer(period, self._check, clock=self._clock)

    def _now(self) -> float:
        return self._clock.now().nanoseconds * 1e-9

    def waiting_for(self) -> list[str]:
        """The names of the conditions that do not hold yet."""
        return [name for name, holds in self._conditions.items() if not holds()]

    def _check(self) -> None:
        if self.is_open:
            return
        missing = self.waiting_for()
        now = self._now()
        if missing:
            if self._give_up_after > 0 and now - self._since >= self._give_up_after:
                self._timer.cancel()
                exit_node(self._node, f'start-up gate: no {", ".join(missing)} in '
                                      f'{now - self._since:.0f} s (gate_timeout); exiting so '
                                      f'that a new process tries again')
                return
            if now - self._warned >= self._warn_every:
                self._warned = now
                self._node.get_logger().warning(
                    f'start-up gate: waiting {now - self._since:.1f} s for {", ".join(missing)}')
            return
        self.is_open = True
        self._timer.cancel()
        self._node.get_logger().info(f'start-up gate open after {now - self._since:.2f} s')
        if self._on_open is not None:
            self._on_open()


def exit_node(node: Node, reason: str, code: int = 3) -> None:
    """End the process from inside a callback: log ``reason``, shut the node's context down;
    :func:`run_node` then prints the reason as one line and returns ``code``."""
    node.get_logger().error(reason)
    node.exit_reason = (code, f'{node.get_name()}: {reason}')   # type: ignore[attr-defined]
    rclpy.try_shutdown(context=node.context)


def has_readers(node: Node, writer, names: Sequence[str]) -> bool:
    """True once the nodes called ``names`` subscribe to ``writer``'s topic and the writer has
    matched every subscription the graph shows on it. Names, not a count: others may listen
    too (``aibo-gait learn``'s progress monitor reads ``step_phase``)."""
    infos = node.get_subscriptions_info_by_topic(writer.topic_name)
    return (set(names) <= {i.node_name for i in infos}
            and writer.get_subscription_count() >= len(infos))


def subscribe_fields(node: Node, msg_type, topic: str, callback, qos, fields: Sequence[str]):
    """A raw subscription whose ``callback`` gets a view of only ``fields`` of each message
    (aibo_gait_ros.cdr.CdrReader: a few µs instead of rclpy's 70–230 µs message object per
    per-frame message). The view has the message's attribute paths for those fields, so the
    conversions read it as they read a message. Bytes that cannot be read are skipped with a
    warning (at most one a second)."""
    from aibo_gait_ros.cdr import CdrError, CdrReader
    reader = CdrReader(msg_type, fields)

    def on_bytes(data: bytes) -> None:
        try:
            view = reader.read(data)
        except CdrError as exc:
            node.get_logger().warning(f'{topic}: skipped a message: {exc}',
                                      throttle_duration_sec=1.0)
            return
        callback(view)
    return node.create_subscription(msg_type, topic, on_bytes, qos, raw=True)


def subscribe_when_connected(node: Node, msg_type, topic: str, callback, qos, *, writer,
                             readers: Sequence[str],
                             delivered: dict[str, Callable[[], bool]],
                             fields: Sequence[str] | None = None,
                             give_up_after: float = 0.0) -> None:
    """Subscribe to ``topic`` now (no ``readers``), or through a :class:`StartGate` once the
    node's ``writer`` is read by the nodes named in ``readers`` (:func:`has_readers`) and every
    input named in ``delivered`` has delivered a message (the learn graph's start-up order).
    With ``fields``, the subscription is :func:`subscribe_fields`'s."""
    subscribe = (partial(node.create_subscription, msg_type, topic, callback, qos)
                 if fields is None else
                 partial(subscribe_fields, node, msg_type, topic, callback, qos, fields))
    if not readers:
        subscribe()
        return
    StartGate(node, {f'{writer.topic_name} read by {", ".join(readers)}':
                     partial(has_readers, node, writer, tuple(readers)), **delivered}, subscribe,
              give_up_after=give_up_after)


def declare_readers(node: Node) -> tuple[str, ...]:
    """The ``wait_for_readers`` parameter (str[]; [''] or empty: no start-up gate)."""
    return tuple(r for r in node.declare_parameter('wait_for_readers', ['']).value if r)


def declare_gate_timeout(node: Node) -> float:
    """The ``gate_timeout`` parameter (s, steady clock; 0: wait forever): a start-up gate
    still shut after it ends the process (StartGate ``give_up_after``)."""
    value = float(node.declare_parameter('gate_timeout', 0.0).value)
    if value < 0:
        raise AiboGaitError(f'gate_timeout must be >= 0 s, got {value}')
    return value


def latched_qos():
    """Reliable, transient-local, depth 1: a reader that starts later still gets the newest
    message (the current gait, the manager's status, the assessor's progress)."""
    from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
    return QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                      durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)


def reliable_qos(depth: int):
    """Reliable, volatile QoS with the given depth (odometry/fitness inputs: DESIGN §2)."""
    from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
    return QoSProfile(depth=depth, history=QoSHistoryPolicy.KEEP_LAST,
                      reliability=QoSReliabilityPolicy.RELIABLE,
                      durability=QoSDurabilityPolicy.VOLATILE)
