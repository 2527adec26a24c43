"""The learn command's observer node: ground-truth speed per gait and the manager's status.

Runs inside the ``aibo-gait learn`` process (its own rclpy context, spun in a thread). It only
listens: ``<ns>/step_phase``, ``<ns>/ground_truth/odom``, ``<ns>/back_switch`` and
``evolution/status``; it writes ``ground_truth.csv`` (evaluation only — the learning nodes
never see ground truth).
"""
from __future__ import annotations

import csv
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Sequence

import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.experimental import EventsExecutor
from std_msgs.msg import Bool

from aibo_gait_ros.conversions import time_to_ns, twist_to_array
from aibo_gait_ros.learn.truth import TRUTH_FIELDS, TruthRecord, TruthSpeed
from aibo_gait_ros.msg import EvolutionStatus, StepPhase
from aibo_gait_ros.nodes.common import reliable_qos, subscribe_fields



def _topic(ns: str, name: str) -> str:
    return f'/{ns}/{name}' if ns else f'/{name}'


class _Robot:
    def __init__(self, ns: str, sink) -> None:
        self.ns = ns
        self.truth = TruthSpeed()
        self.phase: OrderedDict[int, str] = OrderedDict()
        self.twist: OrderedDict[int, np.ndarray] = OrderedDict()
        self.last_stamp = 0.0
        self.sink = sink

    def _match(self, ns_stamp: int) -> None:
        if ns_stamp in self.phase and ns_stamp in self.twist:
            rec = self.truth.frame(ns_stamp * 1e-9, self.phase.pop(ns_stamp),
                                   self.twist.pop(ns_stamp))
            if rec is not None:
                self.sink(self.ns, rec)
        for d in (self.phase, self.twist):
            while len(d) > 500:
                d.popitem(last=False)

    def on_phase(self, m: StepPhase) -> None:
        ns = time_to_ns(m.header.stamp)
        self.last_stamp = ns * 1e-9
        self.phase[ns] = m.gait_id
        self._match(ns)

    def on_truth(self, m: Odometry) -> None:
        ns = time_to_ns(m.header.stamp)
        self.twist[ns] = twist_to_array(m.twist.twist)
        self._match(ns)

    def on_switch(self, m: Bool) -> None:
        self.truth.switch(self.last_stamp, m.data)


class LearnMonitor:
    """Listens to a learning graph; thread-safe snapshot of the latest status."""

    def __init__(self, namespaces: Sequence[str], out_dir: Path, *, domain_id: int | None = None):
        self.out_path = out_dir / 'ground_truth.csv'
        self.status: EvolutionStatus | None = None
        self.records: dict[str, TruthRecord] = {}
        self._lock = threading.Lock()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('aibo_gait_learn_monitor', context=self.context)
        self.robots = [_Robot(ns, self._write) for ns in namespaces]
        q = reliable_qos(250)
        for r in self.robots:
            # two messages a frame: read only the fields used (nodes.common.subscribe_fields)
            subscribe_fields(self.node, StepPhase, _topic(r.ns, 'step_phase'), r.on_phase, q,
                             ('header.stamp', 'gait_id'))
            subscribe_fields(self.node, Odometry, _topic(r.ns, 'ground_truth/odom'),
                             r.on_truth, q, ('header.stamp', 'twist.twist'))
            self.node.create_subscription(Bool, _topic(r.ns, 'back_switch'), r.on_switch, q)
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
        self.node.create_subscription(
            EvolutionStatus, '/evolution/status', self._on_status,
            QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                       durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
        # no timers here: the EventsExecutor's per-message cost is a fraction of the
        # SingleThreadedExecutor's (2 messages a frame); spun with spin_once (nodes/common.py)
        self.executor = EventsExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        new = not self.out_path.exists()
        self._file = open(self.out_path, 'a', newline='')
        self._csv = csv.writer(self._file)
        if new:
            self._csv.writerow(TRUTH_FIELDS)
            self._file.flush()

    def _spin(self) -> None:
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except Exception:   # shutdown races: the context went away under spin_once
            pass

    def start(self) -> None:
        self._thread.start()

    def _on_status(self, m: EvolutionStatus) -> None:
        with self._lock:
            self.status = m

    def _write(self, ns: str, rec: TruthRecord) -> None:
        with self._lock:
            self.records[rec.gait_id] = rec
            self._csv.writerow([ns, rec.gait_id, *(f'{v:.6f}' for v in rec.speed), rec.frames,
                                f'{rec.start:.3f}', f'{rec.end:.3f}'])
            self._file.flush()

    def truth_for(self, gait_id: str) -> TruthRecord | None:
        with self._lock:
            return self.records.get(gait_id)

    def close(self) -> None:
        for r in self.robots:
            rec = r.truth.flush()
            if rec is not None:
                self._write(r.ns, rec)
        rclpy.try_shutdown(context=self.context)
        self._thread.join(2.0)
        self.node.destroy_node()
        self._file.close()
