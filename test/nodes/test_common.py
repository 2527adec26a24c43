"""nodes/_common.run_node: the ``executor`` parameter every node started by it has."""
from __future__ import annotations

import time

import pytest


def test_unknown_executor_is_a_one_line_error(start_node):
    """executor:=bogus ends the node with exit code 2 and a reason naming the choices."""
    proc = start_node('odometry_estimator', ros_args=['-p', 'executor:=bogus'])
    deadline = time.monotonic() + 20.0
    while proc.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert proc.proc.returncode == 2, proc.output()
    assert "executor must be one of ('single_threaded', 'events')" in proc.output()
    assert 'Traceback' not in proc.output()


@pytest.mark.parametrize('exe', ['motion_requester', 'fitness_assessor', 'evolution_manager'])
def test_events_executor_node_stops_cleanly_on_sigint(start_node, tmp_path, exe):
    """A node on the EventsExecutor shuts down on SIGINT (what the supervisor and Ctrl-C send)
    with exit code 0; the evolution manager accepts the parameter although every other one of
    its parameters is fixed for a run."""
    extra = ['-p', f'out_dir:={tmp_path / "run"}'] if exe == 'evolution_manager' else []
    proc = start_node(exe, ros_args=['-p', 'executor:=events', *extra])
    assert proc.wait_for_output('[INFO]', 20.0), proc.output()
    time.sleep(0.5)
    assert proc.alive(), proc.output()
    assert proc.stop() == 0, proc.output()
