"""The learn supervisor on real node processes: restarts, their parameters, and configuration
errors that are not retried."""
from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest

import harness
from aibo_gait_ros.learn.graph import NodeSpec
from aibo_gait_ros.learn.supervisor import Supervisor, SupervisorError


def _poll_until(sup: Supervisor, predicate, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        sup.poll()
        if predicate():
            return True
        time.sleep(0.05)
    return False


def test_a_configuration_error_is_not_retried(tmp_path, domain_id):
    """A node refused a parameter (batch_frames 99, outside 1..16) exits 2 with a one-line
    reason: poll() raises it at once, naming the node and the reason, with no restart."""
    sup = Supervisor([NodeSpec('walking_engine', '', {'batch_frames': 99})], tmp_path,
                     env=harness.ros_env(domain_id))
    sup.start()
    try:
        with pytest.raises(SupervisorError) as err:
            _poll_until(sup, lambda: False, 60.0)
    finally:
        sup.stop()
    text = str(err.value)
    assert text.startswith('walking_engine stopped on a configuration error: ')
    assert 'batch_frames' in text and '\n' not in text
    assert sup.nodes[0].restarts == 0


def test_a_killed_node_restarts_with_its_restart_parameters_without_blocking(tmp_path,
                                                                            domain_id):
    """kill -9: the node is restarted after its back-off with the spec's restart_parameters
    (their own parameter file); poll() returns at once meanwhile instead of sleeping."""
    spec = NodeSpec('motion_requester', '', {'rate': 5.0}, restart_parameters={'rate': 7.0})
    sup = Supervisor([spec], tmp_path, env=harness.ros_env(domain_id))
    sup.start()
    m = sup.nodes[0]
    try:
        assert _poll_until(sup, lambda: 'scenario' in m.log_path.read_text()
                           or time.monotonic() - m.started_at > 3.0, 30.0)
        first = m.proc.pid
        os.kill(first, signal.SIGKILL)
        m.proc.wait(10.0)
        t0 = time.monotonic()
        sup.poll()                                   # schedules the restart
        assert time.monotonic() - t0 < 0.1 and m.restart_at is not None
        assert _poll_until(sup, lambda: m.proc.pid != first, 10.0)
        cmd = Path(f'/proc/{m.proc.pid}/cmdline').read_bytes().split(b'\0')
        restart_file = tmp_path / 'params' / 'motion_requester.restart.yaml'
        assert str(restart_file).encode() in cmd and 'rate: 7.0' in restart_file.read_text()
        assert m.restarts == 1
    finally:
        sup.stop()
