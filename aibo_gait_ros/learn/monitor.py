"""The learn command's observer node: ground-truth speed per gait and the manager's status.

Runs inside the ``aibo-gait learn`` process (its own rclpy context, spun in a thread). It only
listens: ``<ns>/step_phase_batch`` (each frame's gait id), ``<ns>/sensor_batch`` (each frame's
ground truth and back switch) and ``evolution/status``; it writes ``ground_truth.csv``
(evaluation only — the learning nodes never see ground truth).
"""
from __future__ import annotations

import csv
import threading
from pathlib import Path
from typing import Sequence

import numpy as np
import rclpy
from rclpy.context import Context
from rclpy.experimental import EventsExecutor

from aibo_gait_ros.conversions import (InputMessageError, batch_stamps_ns,
                                       sensor_batch_back_switch, sensor_batch_truth_twist)
from aibo_gait_ros.learn.graph import MONITOR_NODE
from aibo_gait_ros.learn.truth import TRUTH_FIELDS, TruthRecord, TruthSpeed
from aibo_gait_ros.msg import EvolutionStatus, SensorBatch, StepPhaseBatch
from aibo_gait_ros.nodes.common import reliable_qos, subscribe_fields

def _topic(ns: str, name: str) -> str:
    return f'/{ns}/{name}' if ns else f'/{name}'


class _Robot:
    """One robot's frames: the gait ids of step_phase_batch matched by stamp to the true twist
    and back switch of sensor_batch (the engine's phases for a frame may arrive before or
    after the bridge's sensors for it)."""

    def __init__(self, ns: str, sink) -> None:
        self.ns = ns
        self.truth = TruthSpeed()
        self.sink = sink
        self.phase_ns = np.zeros(0, dtype=np.int64)     # step clock, in order
        self.phase_gait: list[str] = []
        self.frame_ns = np.zeros(0, dtype=np.int64)     # sensor frames not matched yet
        self.frame_twist = np.zeros((0, 3))
        self.frame_switch = np.zeros(0, dtype=bool)

    def on_phase_batch(self, m) -> None:
        ns = np.asarray(batch_stamps_ns(m), dtype=np.int64)
        if len(ns) != len(m.gait_ids) or not len(ns):
            return
        new = ns > (self.phase_ns[-1] if len(self.phase_ns) else -1)
        self.phase_ns = np.concatenate([self.phase_ns, ns[new]])
        self.phase_gait += [g for g, keep in zip(m.gait_ids, new) if keep]
        self._match()

    def on_sensor_batch(self, m) -> None:
        try:
            twist = sensor_batch_truth_twist(m)
            switch = sensor_batch_back_switch(m)
        except InputMessageError:
            return
        if not len(twist):
            return                                     # no ground truth published
        self.frame_ns = np.concatenate([self.frame_ns,
                                        np.asarray(batch_stamps_ns(m), dtype=np.int64)])
        self.frame_twist = np.concatenate([self.frame_twist, twist])
        self.frame_switch = np.concatenate([self.frame_switch, switch])
        if len(self.frame_ns) > 500:                   # no step clock for 4 s: keep the last
            self.frame_ns, self.frame_twist = self.frame_ns[-500:], self.frame_twist[-500:]
            self.frame_switch = self.frame_switch[-500:]
        self._match()

    def _match(self) -> None:
        if not len(self.phase_ns) or not len(self.frame_ns):
            return
        ready = self.frame_ns <= self.phase_ns[-1]     # their phase has come, or never will
        if not ready.any():
            return
        fns = self.frame_ns[ready]
        i = np.minimum(np.searchsorted(self.phase_ns, fns), len(self.phase_ns) - 1)
        hit = self.phase_ns[i] == fns
        if hit.any():
            for rec in self.truth.frames(fns[hit] * 1e-9, [self.phase_gait[k] for k in i[hit]],
                                         self.frame_twist[ready][hit],
                                         self.frame_switch[ready][hit]):
                self.sink(self.ns, rec)
        keep = ~ready
        self.frame_ns, self.frame_twist = self.frame_ns[keep], self.frame_twist[keep]
        self.frame_switch = self.frame_switch[keep]
        # the step clock is kept from the oldest unmatched frame on (2 s at most)
        start = self.frame_ns[0] if len(self.frame_ns) else self.phase_ns[-1]
        cut = int(np.searchsorted(self.phase_ns, min(start, self.phase_ns[-1] - 2_000_000_000)))
        if cut:
            self.phase_ns = self.phase_ns[cut:]
            del self.phase_gait[:cut]


class LearnMonitor:
    """Listens to a learning graph; thread-safe snapshot of the latest status."""

    def __init__(self, namespaces: Sequence[str], out_dir: Path, *, domain_id: int | None = None):
        self.out_path = out_dir / 'ground_truth.csv'
        self.status: EvolutionStatus | None = None
        self.records: dict[str, TruthRecord] = {}
        self._lock = threading.Lock()
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(MONITOR_NODE, context=self.context)
        self.robots = [_Robot(ns, self._write) for ns in namespaces]
        q = reliable_qos(250)
        for r in self.robots:
            # two messages a batch: read only the fields used (nodes.common.subscribe_fields)
            subscribe_fields(self.node, StepPhaseBatch, _topic(r.ns, 'step_phase_batch'),
                             r.on_phase_batch, q, ('stamps', 'gait_ids'))
            subscribe_fields(self.node, SensorBatch, _topic(r.ns, 'sensor_batch'),
                             r.on_sensor_batch, q, ('stamps', 'back_switch', 'truth_twist'))
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy
        self.node.create_subscription(
            EvolutionStatus, '/evolution/status', self._on_status,
            QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                       durability=QoSDurabilityPolicy.TRANSIENT_LOCAL))
        # no timers here: the EventsExecutor's per-message cost is a fraction of the
        # SingleThreadedExecutor's (2 messages a batch); spun with spin_once (nodes/common.py)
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
