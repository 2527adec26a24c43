"""The learn graph's start-up gate (nodes/startup.StartGate) over real DDS.

The walking engine with ``wait_for_readers`` (node names) answers no frame until those nodes
read its ``step_phase`` and its writer has matched them; the odometry estimator and the fitness
assessor with ``wait_for_readers`` subscribe to ``step_phase`` only once their other inputs
have delivered and the named nodes read their own output. So the engine's first answer — the start of sim time in
the learn graph — proves every link of the graph is up (without it a first-window step result
can be lost to a late-matched ``step_odometry`` link).
"""
from __future__ import annotations

import re

import pytest
from builtin_interfaces.msg import Time
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header

from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS
from aibo_gait_ros.msg import FitnessReport, FootContacts

from fake_frames import FakeFrames


class SensorStreams:
    """joint_states at 50 Hz from the start; foot_contacts and imu switched on one at a time
    by the test (the per-frame topics the gated nodes read here)."""

    def __init__(self, ros):
        self.node = ros.node('sensors')
        self.joints = self.node.create_publisher(JointState, 'joint_states', 10)
        self.contacts = self.node.create_publisher(FootContacts, 'foot_contacts', 10)
        self.imu = self.node.create_publisher(Imu, 'imu', 10)
        self.on: set[str] = set()
        self.node.create_timer(0.02, self._tick)

    def _tick(self) -> None:
        header = Header(stamp=Time(sec=1))
        self.joints.publish(JointState(header=header, name=list(JOINT_NAMES),
                                       position=[0.0] * 12))
        if 'contacts' in self.on:
            self.contacts.publish(FootContacts(header=header, names=list(LEGS),
                                               contact=[False, False, True, True]))
        if 'imu' in self.on:
            msg = Imu(header=header)
            msg.linear_acceleration.z = 9.81
            self.imu.publish(msg)


def _opened(proc) -> bool:
    return 'start-up gate open' in proc.output()


@pytest.mark.parametrize('executor', ['single_threaded', 'events'])
def test_engine_answers_only_once_the_graph_is_connected(ros, start_node, executor):
    """Each gate stays shut while one of its conditions is missing (no foot_contacts, no imu,
    no fitness reader) and opens once it is there; the engine answers its first frame only
    after both gated nodes have opened and subscribed to step_phase.

    The test's 'engine waited for the gate' bound (5.5 s) is the sum of the spin_for waits
    below, all made while a named step_phase reader was missing. FakeFrames reads step_phase
    all along: a count of readers would have opened the engine's gate too early."""
    ex = ['-p', f'executor:={executor}']
    # the test's FakeFrames reads step_phase too: the gate names its readers, it does not
    # count them (aibo-gait learn's monitor is such a third reader)
    engine = start_node('walking_engine', ros_args=[
        *ex, '-p', 'wait_for_readers:=[odometry_estimator, fitness_assessor]',
        '-p', 'publish_frames:=true'])
    frames = FakeFrames(ros)
    sensors = SensorStreams(ros)
    assert ros.spin_until(lambda: 'gait ers7_initial' in engine.output(), 30.0), engine.output()
    ros.spin_for(1.5)
    assert frames.commands == [], 'the engine answered with neither gated node running'

    # the test's node fitness_listener is the assessor's fitness reader; the odometry
    # estimator has its reader
    # (the assessor) as soon as both run
    # the per-frame inputs (SensorStreams publishes the standard topics one by one)
    frames_in = ['-p', 'input:=frames']
    odometry = start_node('odometry_estimator',
                          ros_args=[*ex, *frames_in, '-p', 'wait_for_readers:=[fitness_assessor]'])
    assessor = start_node('fitness_assessor',
                          ros_args=[*ex, *frames_in, '-p', 'wait_for_readers:=[fitness_listener]'])
    assert ros.spin_until(lambda: '[INFO]' in odometry.output()
                          and '[INFO]' in assessor.output(), 30.0)
    ros.spin_for(2.0)
    # joint_states flow (SensorStreams, every 20 ms), but no foot_contacts, no imu and
    # no fitness reader yet: both gates shut, so the engine still waits
    assert not _opened(odometry) and not _opened(assessor)
    assert frames.commands == []

    sensors.on.add('contacts')
    assert ros.spin_until(lambda: _opened(odometry), 20.0), odometry.output()
    ros.spin_for(1.0)
    assert frames.commands == [], 'the engine answered before the assessor subscribed'

    sensors.on.add('imu')
    ros.spin_for(1.0)
    assert not _opened(assessor), 'the assessor opened without a fitness reader'
    ros.node('fitness_listener').create_subscription(FitnessReport, 'fitness', lambda m: None,
                                                     10)
    assert ros.spin_until(lambda: _opened(assessor), 20.0), assessor.output()
    assert ros.spin_until(lambda: len(frames.commands) >= 50, 30.0), engine.output()
    assert _opened(engine)
    # the gate's log line says how long it waited: at least the 1.5 + 2 + 1 + 1 s above
    waited = float(re.search(r'start-up gate open after ([0-9.]+) s', engine.output())[1])
    assert waited >= 5.5, engine.output()
    assert engine.alive() and odometry.alive() and assessor.alive()


@pytest.mark.parametrize('node, waits_for', [
    ('fitness_assessor', 'a message on sensor_batch'),
    ('odometry_estimator', 'a message on sensor_batch'),
])
def test_a_gate_still_shut_after_gate_timeout_ends_the_process(ros, start_node, node, waits_for):
    """``gate_timeout`` 2 s and no inputs at all: the node exits with code 3 and a one-line
    reason naming what never came (the learn graph sets 30 s, graph.GATE_TIMEOUT: the
    supervisor then starts a new process, the way out of Fast DDS shared memory that never
    delivers to a process restarted after a kill -9)."""
    proc = start_node(node, ros_args=['-p', 'executor:=events', '-p', 'gate_timeout:=2.0',
                                      '-p', 'wait_for_readers:=[nobody]'])
    try:
        code = proc.proc.wait(timeout=30.0)
    except Exception:                       # noqa: BLE001 - still running: say why
        raise AssertionError(proc.output()) from None
    assert code == 3, proc.output()
    out = proc.output()
    line = [x for x in out.splitlines() if x.startswith(f'{node}: start-up gate: no ')]
    assert len(line) == 1 and waits_for in line[0] and 'gate_timeout' in line[0], out
