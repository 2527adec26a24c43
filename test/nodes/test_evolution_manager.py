"""The evolution_manager node over real DDS, with scripted assessors.

The scripted assessor is this test's own rclpy node: per robot namespace it subscribes
``gait_parameters`` (reliable, transient local, as the walking engine does) and publishes
``fitness`` reports, answering each gait id once with a known function of the genes, after a
delay of its own, or with whatever a test's script says (invalid, nothing, garbage).
"""
from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from aibo_gait_ros.core.evolution.manager import parse_gait_id
from aibo_gait_ros.core.evolution.registry import build_optimizer
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.schema import GaitSet, load_gait, load_schema, save_gait

SCHEMA = load_schema()
X0 = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml').as_array(SCHEMA)


def fitness_of(genes) -> float:
    """A known positive function of the genes, peaked away from the seed."""
    u = (np.asarray(genes, dtype=float) - SCHEMA.lower) / (SCHEMA.upper - SCHEMA.lower)
    u0 = (X0 - SCHEMA.lower) / (SCHEMA.upper - SCHEMA.lower)
    return float(math.exp(-200.0 * np.sum((u - u0 - 0.02) ** 2)))


class Assessor:
    """Scripted assessors for several robot namespaces in one test node."""

    def __init__(self, ros, robots=('',), delays=None,
                 script: Callable[[str, str, np.ndarray], object] | None = None) -> None:
        from rclpy.qos import QoSDurabilityPolicy, QoSProfile, QoSReliabilityPolicy

        from aibo_gait_ros.msg import EvolutionStatus, FitnessReport, GaitParameters
        self.FitnessReport = FitnessReport
        self.node = ros.node('scripted_assessor')
        latched = QoSProfile(depth=1, reliability=QoSReliabilityPolicy.RELIABLE,
                             durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
        reliable = QoSProfile(depth=50, reliability=QoSReliabilityPolicy.RELIABLE)
        self.delays = dict(delays or {})
        self.script = script
        self.received: list[tuple[str, str, np.ndarray]] = []     # robot, gait id, genes
        self.seen: set[str] = set()
        self.pending: list[tuple[float, str, object]] = []
        self.hold = False
        self.pubs = {}
        self.statuses: list = []
        for r in robots:
            t = (lambda n: f'{r}/{n}') if r else (lambda n: n)
            self.pubs[r] = self.node.create_publisher(FitnessReport, t('fitness'), reliable)
            self.node.create_subscription(GaitParameters, t('gait_parameters'),
                                          lambda m, robot=r: self._on_gait(robot, m), latched)
        self.node.create_subscription(EvolutionStatus, 'evolution/status', self.statuses.append,
                                      latched)
        self.node.create_timer(0.01, self._pump)

    def report(self, gait_id: str, fitness: float, valid: bool = True, status: str = 'ok'):
        m = self.FitnessReport()
        m.gait_id, m.fitness, m.valid, m.status = gait_id, float(fitness), valid, status
        m.error, m.vibration, m.steps_assessed, m.assessed_seconds = 0.1, 0.2, 5, 3.0
        m.measured_mean.linear.x, m.requested_mean.linear.x = 0.25, 0.6
        return m

    def _on_gait(self, robot: str, msg) -> None:
        if msg.gait_id in self.seen:
            return
        self.seen.add(msg.gait_id)
        assert list(msg.names) == list(SCHEMA.names)
        genes = np.array(msg.values)
        self.received.append((robot, msg.gait_id, genes))
        answers = self.script(robot, msg.gait_id, genes) if self.script else None
        if answers is None:
            answers = [self.report(msg.gait_id, fitness_of(genes))]
        due = time.monotonic() + self.delays.get(robot, 0.0)
        self.pending += [(due, robot, a) for a in answers]

    def _pump(self) -> None:
        if self.hold:
            return
        now = time.monotonic()
        for item in [p for p in self.pending if p[0] <= now
                     and self.pubs[p[1]].get_subscription_count() > 0]:   # else it would be lost
            self.pending.remove(item)
            self.pubs[item[1]].publish(item[2])


def manager_args(out: Path, **params) -> list[str]:
    args = []
    for k, v in dict({'out_dir': str(out), 'run_id': 'T'}, **params).items():
        args += ['-p', f'{k}:={v}']
    return args


def history(out: Path) -> list[dict[str, str]]:
    with open(out / 'history.csv', newline='') as f:
        return list(csv.DictReader(f))


def reference_state(seed: int, population: int, evaluations: int) -> dict:
    """The optimizer state after `evaluations` sequential tells of fitness_of, computed here."""
    opt = build_optimizer('paper', X0, SCHEMA, seed=seed, population_size=population)
    for _ in range(evaluations):
        (c,) = opt.ask_candidates(1)
        opt.tell([c], [fitness_of(c.x)])
    return opt.state_dict()


def test_dispatch_requeue_on_invalid_and_timeout_and_ignored_reports(ros, start_node, tmp_path):
    """One robot: an invalid report and a silent attempt are re-queued as new attempts; an unknown id, a NaN and a duplicate are ignored; 6 evaluations, then done with history, status and best_gait.yaml."""
    out = tmp_path / 'run'

    def script(robot, gid, genes):
        key = parse_gait_id(gid)[1]
        a = Assessor.report
        if gid.endswith('g0/i1/a0'):
            return [a(asr, gid, 0.9, valid=False, status='fallen')]
        if gid.endswith('g0/i2/a0'):
            return []                                        # never answered: timeout
        if key == 'g0/i0':
            good = a(asr, gid, fitness_of(genes))
            return [a(asr, 'nobody/g0/i0/a0', 0.5), a(asr, gid, math.nan), good, good]
        return None

    asr = Assessor(ros, script=script)
    proc = start_node('evolution_manager', ros_args=manager_args(
        out, population_size=3, max_evaluations=6, timeout=1.5, seed=2))
    assert ros.spin_until(lambda: 'done:' in proc.output(), 40), proc.output()
    ros.spin_for(0.3)
    ids = [g for _, g, _ in asr.received]
    assert ids[:5] == ['T/g0/i0/a0', 'T/g0/i1/a0', 'T/g0/i1/a1', 'T/g0/i2/a0', 'T/g0/i2/a1']
    assert len(ids) == len(set(ids)) == 8
    rows = history(out)
    assert [r['outcome'] for r in rows].count('told') == 6
    assert [(r['gait_id'], r['outcome']) for r in rows if r['outcome'] != 'told'] == [
        ('T/g0/i1/a0', 'invalid'), ('T/g0/i2/a0', 'timeout')]
    assert proc.output().count('report ignored') == 3
    by_id = {g: v for _, g, v in asr.received}
    for r in rows:                       # the history's genes are the dispatched genes
        np.testing.assert_array_equal([float(r[n]) for n in SCHEMA.names], by_id[r['gait_id']])
    told = [r for r in rows if r['outcome'] == 'told']
    assert all(float(r['fitness']) == fitness_of(by_id[r['gait_id']]) for r in told)
    best_row = max(told, key=lambda r: float(r['fitness']))
    best = load_gait(out / 'best_gait.yaml', SCHEMA)
    np.testing.assert_array_equal(best.as_array(SCHEMA), by_id[best_row['gait_id']])
    status = asr.statuses[-1]
    assert status.evaluations == 6 and status.generation == 2
    assert status.best_fitness == float(best_row['fitness'])
    assert status.best.gait_id == best_row['gait_id'].rsplit('/', 1)[0]
    assert proc.alive()                  # done: keeps running and publishing status
    # a larger budget while running: three more evaluations; the optimizer cannot change
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient
    client = AsyncParameterClient(asr.node, 'evolution_manager')
    assert client.wait_for_services(10.0)
    fut = client.set_parameters([Parameter('max_evaluations', value=9),
                                 Parameter('optimizer', value='cmaes')])
    assert ros.spin_until(fut.done, 10)
    assert [r.successful for r in fut.result().results] == [True, False]
    assert ros.spin_until(lambda: proc.output().count('done:') == 2, 20), proc.output()
    assert [r['outcome'] for r in history(out)].count('told') == 9


def test_kill9_then_resume_continues_with_identical_state(ros, start_node, tmp_path):
    """kill -9 with an attempt in flight after 6 evaluations; resumed, the manager re-sends that individual as a new attempt and ends in the optimizer state of an uninterrupted run."""
    out = tmp_path / 'run'
    asr = Assessor(ros)
    params = dict(population_size=4, max_evaluations=12, seed=5, timeout=30.0)
    held: list = []

    def script(robot, gid, genes):
        if len(asr.received) > 6:
            held.append(gid)
            return []
        return None
    asr.script = script
    first = start_node('evolution_manager', name='manager_a', ros_args=manager_args(out, **params))
    assert ros.spin_until(lambda: held, 30), first.output()
    ros.spin_for(0.3)
    first.kill()
    cp = json.loads((out / 'checkpoint.json').read_text())
    assert cp['optimizer']['evaluations'] == 6
    assert [a['gait_id'] for a in cp['manager']['in_flight']] == held == ['T/g1/i2/a0']
    assert cp['optimizer'] == {**reference_state(5, 4, 6), 'handed': [2]}
    asr.script = None
    second = start_node('evolution_manager', name='manager_b',
                        ros_args=manager_args(out, resume='true', **params))
    assert ros.spin_until(lambda: 'done:' in second.output(), 40), second.output()
    assert 'resumed run T' in second.output()
    ids = [g for _, g, _ in asr.received]
    assert ids[7] == 'T/g1/i2/a1' and len(ids) == len(set(ids)) == 13
    np.testing.assert_array_equal(asr.received[7][2], asr.received[6][2])
    cp = json.loads((out / 'checkpoint.json').read_text())
    assert cp['optimizer'] == reference_state(5, 4, 12)
    rows = history(out)
    assert [r['gait_id'] for r in rows] == [i for i in ids if i != 'T/g1/i2/a0']


def test_new_run_seeded_from_earlier_best(ros, start_node, tmp_path):
    """seed_from an earlier run's directory: the population is built around its best_gait.yaml (the seed itself is member 0 with include_seed); after Ctrl-C and resume the seed is re-sent as a new attempt."""
    earlier = tmp_path / 'earlier'
    earlier.mkdir()
    genes = np.clip(X0 + 0.7 * SCHEMA.radius, SCHEMA.lower, SCHEMA.upper)
    save_gait(GaitSet('best_gait', dict(zip(SCHEMA.names, genes.tolist()))),
              earlier / 'best_gait.yaml', schema=SCHEMA)
    asr = Assessor(ros, script=lambda *a: [])
    proc = start_node('evolution_manager', ros_args=manager_args(
        tmp_path / 'new', seed_from=str(earlier), optimizer_options="'{\"include_seed\": true}'"))
    assert ros.spin_until(lambda: asr.received, 20), proc.output()
    np.testing.assert_array_equal(asr.received[0][2], genes)
    assert str(earlier / 'best_gait.yaml') in proc.output()
    # Ctrl-C with the seed in flight, then resume: the seed is walked again as attempt 1
    assert proc.stop() == 0
    again = start_node('evolution_manager', name='manager_resumed', ros_args=manager_args(
        tmp_path / 'new', resume='true'))
    assert ros.spin_until(lambda: len(asr.received) == 2, 20), again.output()
    assert [g for _, g, _ in asr.received] == ['T/g0/i0/a0', 'T/g0/i0/a1']
    np.testing.assert_array_equal(asr.received[1][2], genes)


def test_three_robots_served_in_parallel_with_out_of_order_reports(ros, start_node, tmp_path):
    """Three namespaces answering at their own pace: all three walk at once, reports arrive out of dispatch order, and the run ends in the state of a sequential run."""
    out = tmp_path / 'run'
    robots = ['robot1', 'robot2', 'robot3']
    asr = Assessor(ros, robots=robots, delays={'robot1': 0.6, 'robot2': 0.05, 'robot3': 0.3})
    proc = start_node('evolution_manager', ros_args=manager_args(
        out, population_size=6, max_evaluations=18, seed=9,
        robots='[robot1, robot2, robot3]'))
    assert ros.spin_until(lambda: 'done:' in proc.output(), 40), proc.output()
    rows = history(out)
    assert len(rows) == 18 and {r['robot'] for r in rows} == set(robots)
    dispatch_order = [g for _, g, _ in asr.received]
    told_order = [r['gait_id'] for r in rows]
    assert told_order != dispatch_order[:18] and sorted(told_order) == sorted(dispatch_order)
    first3 = asr.received[:3]
    assert sorted(r for r, _, _ in first3) == robots    # one individual each, before any report
    cp = json.loads((out / 'checkpoint.json').read_text())
    assert cp['optimizer'] == reference_state(9, 6, 18)


def test_a_report_of_an_unknown_id_does_not_set_the_next_take_over(ros, start_node, tmp_path):
    """A report of an unknown id stamped 2e9 s, then the real report stamped 5 s: it is
    ignored, and the next gait takes over at 5 s + handoff_delay (1 s), not 2e9 + 1 s (the
    manager took the stamp of every report before rejecting its id)."""
    from aibo_gait_ros.conversions import float_to_stamp, stamp_to_float
    from aibo_gait_ros.msg import GaitParameters
    from aibo_gait_ros.nodes.common import latched_qos
    out = tmp_path / 'run'

    def script(robot, gid, genes):
        if not gid.endswith('g0/i0/a0'):
            return None
        forged, real = Assessor.report(asr, 'nobody/g0/i0/a0', 0.5), \
            Assessor.report(asr, gid, fitness_of(genes))
        forged.header.stamp, real.header.stamp = float_to_stamp(2e9), float_to_stamp(5.0)
        return [forged, real]

    asr = Assessor(ros, script=script)
    stamps: dict[str, float] = {}
    asr.node.create_subscription(GaitParameters, 'gait_parameters', lambda m: stamps.setdefault(
        m.gait_id, stamp_to_float(m.header.stamp)), latched_qos())
    proc = start_node('evolution_manager', ros_args=manager_args(
        out, population_size=3, max_evaluations=2, seed=2))
    assert ros.spin_until(lambda: 'T/g0/i1/a0' in stamps, 40), proc.output()
    assert 'report ignored: unknown id' in proc.output()
    assert abs(stamps['T/g0/i1/a0'] - 6.0) < 1e-6, stamps
