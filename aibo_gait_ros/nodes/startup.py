"""The learn graph's start-up order: a node subscribes (or answers) only once the graph is connected.

Volatile DDS links that match late lose whatever was published before the match. In the learn
graph's accelerated mode a fast start could end the first assessment window before a link is up.
So the graph opens in order: the odometry estimator and the fitness assessor subscribe to
``step_phase`` only once their other inputs have delivered and their outputs have their readers,
and the walking engine answers no frame — sim time does not start — until its ``step_phase``
writer has matched both (docs/design.md, "Start-up order").
"""
from __future__ import annotations

from functools import partial
from typing import Any, Callable, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from aibo_gait_ros.nodes.common import exit_node, subscribe_fields
from aibo_gait_ros.nodes.parameters import Param

#: node names; if given, the node waits for them (start-up gate); [''] or empty: no gate
WAIT_FOR_READERS = Param(
    'wait_for_readers', [''],
    'node names: the start-up gate opens once these nodes read this node\'s output (matched) '
    "and its inputs have delivered (the learn graph's start-up order); [''] or empty: no gate")
#: s on the steady clock after which a shut gate ends the process (0: wait forever)
GATE_TIMEOUT = Param(
    'gate_timeout', 0.0,
    's on the steady clock; a start-up gate still shut then ends the process with exit code 3 '
    'and a one-line reason, so that a supervisor starts it anew (a new DDS participant); '
    '0: wait forever', 0.0, 3600.0)


def readers(values: dict[str, Any]) -> tuple[str, ...]:
    """The names of ``wait_for_readers`` (empty: no gate)."""
    return tuple(r for r in values['wait_for_readers'] if r)


class StartGate:
    """A start-up gate: calls ``on_open`` once every named condition holds, then never again.

    Conditions are polled on the steady clock; unmet ones are named in a warning every
    ``warn_every`` s.

    ``give_up_after`` (s, 0: never) ends the process when the gate is still shut then, with a
    one-line reason and exit code 3 (:func:`run_node`), so that a supervisor starts it anew.
    Why: Fast DDS's shared-memory transport sometimes never delivers to a subscriber
    restarted after its predecessor was killed with SIGKILL (eProsima/Fast-DDS #5053, #2811,
    open upstream): a fitness assessor restarted by ``aibo-gait learn`` can wait minutes for
    an imu sample while the bridge publishes tens of thousands of frames. A new process, a
    new participant, is the way out.
    """

    def __init__(self, node: Node, conditions: dict[str, Callable[[], bool]],
                 on_open: Callable[[], None] | None = None, *, period: float = 0.01,
                 warn_every: float = 5.0, give_up_after: float = 0.0) -> None:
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


def has_readers(node: Node, writer: Any, names: Sequence[str]) -> bool:
    """True once the nodes called ``names`` subscribe to ``writer``'s topic and the writer has
    matched every subscription the graph shows on it. Names, not a count: others may listen
    too (``aibo-gait learn``'s progress monitor reads the step phase). ``writer`` may be
    several writers of one stream (the step phase per frame and in batches): each named node
    reads one of their topics, and each writer has matched every reader of its own."""
    writers = writer if isinstance(writer, (list, tuple)) else (writer,)
    seen: set[str] = set()
    for w in writers:
        infos = node.get_subscriptions_info_by_topic(w.topic_name)
        if w.get_subscription_count() < len(infos):
            return False
        seen |= {i.node_name for i in infos}
    return set(names) <= seen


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


