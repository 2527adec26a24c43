"""Deterministic sample values for every aibo_gait_ros interface (shared by tests and the
sample publisher process)."""
from __future__ import annotations

from typing import Any

INTERFACES = ('GaitParameters', 'FootContacts', 'StepPhase', 'StepOdometry', 'FitnessReport',
              'EvolutionStatus', 'FitnessProgress', 'BackSwitchEdge', 'SensorBatch',
              'StepPhaseBatch')


def _twist(msg_twist, x: float, y: float, th: float):
    msg_twist.linear.x, msg_twist.linear.y, msg_twist.angular.z = x, y, th
    return msg_twist


def sample(name: str) -> Any:
    """One fully populated message of interface ``name`` (every field non-default)."""
    from aibo_gait_ros import msg as m
    if name == 'GaitParameters':
        g = m.GaitParameters()
        g.header.stamp.sec, g.header.stamp.nanosec, g.header.frame_id = 12, 345, 'base_link'
        g.gait_id = 'run7/g3/i14/a2'
        g.names = ['step_size', 'step_duration', 'rear_lowering_phase']
        g.values = [89.77, 0.512, -0.02]
        return g
    if name == 'FootContacts':
        f = m.FootContacts()
        f.header.stamp.sec = 3
        f.names = ['lf', 'rf', 'lh', 'rh']
        f.contact = [False, False, True, False]
        return f
    if name == 'StepPhase':
        s = m.StepPhase()
        s.header.stamp.nanosec = 8_000_000
        s.gait_id, s.step_index, s.phase, s.step_start = 'ers7_initial', 4_000_000_000, 0.625, True
        _twist(s.requested, 0.6, -0.1, 0.25)
        _twist(s.executed, 0.31, -0.05, 0.2)
        return s
    if name == 'StepOdometry':
        o = m.StepOdometry()
        o.header.stamp.sec = 99
        o.gait_id, o.step_index, o.duration = 'g', 17, 0.512
        o.valid, o.reason = False, 'frame gap 24 ms'
        _twist(o.measured, 0.28, 0.01, -0.02)
        _twist(o.measured_swing, 0.27, 0.015, -0.025)
        _twist(o.measured_exact, 0.3, 0.02, -0.03)
        _twist(o.measured_forearm, 0.29, 0.005, 0.0)
        _twist(o.measured_rigid, 0.295, 0.012, -0.004)
        _twist(o.requested, 0.6, 0.0, 0.0)
        _twist(o.executed, 0.32, 0.0, 0.0)
        o.contact_fraction = [0.41, 0.38]
        return o
    if name == 'FitnessReport':
        r = m.FitnessReport()
        r.gait_id, r.fitness, r.error, r.vibration = 'run/g0/i1/a0', 0.8125, 0.25, 1.5
        r.steps_assessed, r.assessed_seconds, r.valid, r.status = 6, 3.072, True, 'ok'
        _twist(r.measured_mean, 0.35, 0.0, 0.01)
        _twist(r.requested_mean, 0.6, 0.0, 0.0)
        return r
    if name == 'EvolutionStatus':
        e = m.EvolutionStatus()
        e.generation, e.evaluations, e.current_gait_id, e.best_fitness = 2, 31, 'r/g2/i1/a0', 1.25
        e.best = sample('GaitParameters')
        e.population_fitness = [0.5, 1.25, 0.75]
        return e
    if name == 'FitnessProgress':
        f = m.FitnessProgress()
        f.header.stamp.sec, f.header.stamp.nanosec = 17, 250_000_000
        f.last_report_gait_id = 'run/g0/i1/a0'
        f.last_report_stamp.sec, f.last_report_stamp.nanosec = 16, 904_000_000
        return f
    if name == 'BackSwitchEdge':
        b = m.BackSwitchEdge(pressed=True)
        b.header.stamp.sec, b.header.stamp.nanosec = 21, 56_000_000
        return b
    if name == 'SensorBatch':
        from builtin_interfaces.msg import Time
        s = m.SensorBatch()
        s.header.stamp.sec, s.header.stamp.nanosec, s.header.frame_id = 10, 24_000_000, 'base_link'
        s.stamps = [Time(sec=10, nanosec=k * 8_000_000) for k in range(4)]
        s.joint_names = ['lf_rotator', 'lf_abductor']
        s.positions = [0.5, -0.25, 0.51, -0.26, 0.52, -0.27, 0.53, -0.28]
        s.paw_names = ['lh', 'rh']
        s.paw_contacts = [True, False, True, True, False, True, False, False]
        s.accelerations = [0.1, 0.2, 9.8] * 4
        s.back_switch = [False, False, True, True]
        s.truth_pose = [1.0, 2.0, 0.1, 1.0, 0.0, 0.0, 0.0] * 4
        s.truth_twist = [0.3, 0.01, -0.02] * 4
        return s
    if name == 'StepPhaseBatch':
        from builtin_interfaces.msg import Time
        b = m.StepPhaseBatch()
        b.header.stamp.sec = 12
        b.stamps = [Time(sec=12, nanosec=k * 8_000_000) for k in range(3)]
        b.gait_ids = ['run/g0/i1/a0', 'run/g0/i1/a0', 'run/g0/i2/a0']
        b.step_index = [41, 41, 0]
        b.phase = [0.875, 0.9375, 0.0]
        b.step_start = [False, False, True]
        b.requested = [0.6, 0.0, 0.0] * 3
        b.executed = [0.31, 0.0, 0.05] * 3
        return b
    raise KeyError(name)


def to_plain(msg: Any) -> Any:
    """A message as nested plain Python values (for equality across libraries)."""
    if hasattr(msg, 'get_fields_and_field_types'):
        return {k: to_plain(getattr(msg, k)) for k in msg.get_fields_and_field_types()}
    if hasattr(msg, '__dataclass_fields__'):          # rosbags message classes
        return {k: to_plain(getattr(msg, k)) for k in msg.__dataclass_fields__
                if k != '__msgtype__'}
    if isinstance(msg, (list, tuple)):
        return [to_plain(x) for x in msg]
    if hasattr(msg, 'tolist'):                         # numpy / array.array
        return msg.tolist()
    return msg
