"""Fixtures shared by the whole suite (see harness.py)."""
from __future__ import annotations

import os

import pytest

import harness  # (test/ is on pythonpath, setup.cfg)

# Before any rclpy import in this process: loopback-only DDS (every socket on 127.0.0.1),
# inherited by every process a test starts.
harness.loopback_env(os.environ)
# the transport of `aibo-gait` (cli.ensure_local_dds) where the loopback profile does not
# apply (a test's own SUBNET run): UDP, not shared memory
os.environ.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')


@pytest.fixture
def domain_id():
    """A ROS_DOMAIN_ID of this test's own, held machine-wide until the test ends."""
    lease = harness.lease_domain()
    try:
        yield lease.domain_id
    finally:
        lease.release()


@pytest.fixture
def ros(domain_id):
    """An isolated rclpy context + executor on the test's own domain."""
    with harness.ros_context(domain_id) as ctx:
        yield ctx


@pytest.fixture
def start_node(domain_id, tmp_path):
    """Start real node processes on the test's domain; all are stopped at teardown."""
    procs: list[harness.NodeProcess] = []

    def start(exe, **kw):
        p = harness.start_node(exe, domain_id=domain_id, log_dir=tmp_path / 'logs', **kw)
        procs.append(p)
        return p

    yield start
    for p in procs:
        p.stop()
