"""nodes.common.run_node: the ``executor`` parameter every node started by it has."""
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
    assert ("odometry_estimator: executor must be one of single_threaded, events, got 'bogus'"
            in proc.output())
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


_CONSTRUCTOR_CUT = '''
import sys, rclpy
from rclpy.node import Node
from std_msgs.msg import Bool
from aibo_gait_ros.nodes.common import run_node

class Cut(Node):
    """Its constructor publishes after the context went down, as Ctrl-C does mid-way."""
    def __init__(self):
        super().__init__('constructor_cut')
        pub = self.create_publisher(Bool, 'cut', 1)
        rclpy.shutdown()          # what rclpy's SIGINT handler does
        pub.publish(Bool(data=True))

sys.exit(run_node(Cut))
'''


def test_ctrl_c_inside_a_constructor_is_a_clean_shutdown(domain_id, tmp_path):
    """A node whose constructor publishes after Ctrl-C shut the context down (the evolution
    manager's first status: "publisher's context is invalid") exits 0
    without a traceback: run_node takes the RCLError of a shut context for the shutdown."""
    import subprocess
    import sys

    import harness
    r = subprocess.run([sys.executable, '-c', _CONSTRUCTOR_CUT], env=harness.ros_env(domain_id),
                       capture_output=True, text=True, timeout=60,
                       cwd=tmp_path)      # the installed package, not the checkout's sources
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'Traceback' not in r.stderr


_BUSY = '''
import sys, time
from rclpy.node import Node
from aibo_gait_ros.nodes.common import run_node

class Busy(Node):
    """Inside a callback almost all the time: 45 ms of work every 50 ms."""
    def __init__(self):
        super().__init__('busy')
        self.create_timer(0.05, self.work)
        print('ready', flush=True)
    def work(self):
        t = time.monotonic()
        while time.monotonic() - t < 0.045:
            pass

sys.exit(run_node(Busy, sys.argv))
'''


@pytest.mark.parametrize('executor', ['events', 'single_threaded'])
def test_sigint_inside_a_callback_exits_without_a_fatal_log(domain_id, tmp_path, executor):
    """SIGINT while a callback runs (what the supervisor sends at the end of every learn run):
    exit 0, and no "[FATAL] Exception in 'timers' callback" (the EventsExecutor's log of a
    KeyboardInterrupt raised inside the callback, printed by every node of every fresh run
    before run_node left SIGINT to rclpy's handler alone) and no traceback."""
    import signal
    import subprocess
    import sys

    import harness
    proc = subprocess.Popen([sys.executable, '-c', _BUSY, '--ros-args', '-p',
                             f'executor:={executor}'], env=harness.ros_env(domain_id),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            cwd=tmp_path)      # the installed package, not the checkout's
    try:
        assert proc.stdout.readline().strip() == 'ready'
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert 'FATAL' not in err and 'Traceback' not in err, err
