"""Fixtures shared by the whole suite (see harness.py)."""
from __future__ import annotations

import os

import pytest

# Before any rclpy import in this process: loopback-only discovery.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
# the transport of `aibo-gait` (cli.ensure_local_dds): UDP on loopback, not shared memory
os.environ.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')

import harness  # noqa: E402  (test/ is on pythonpath, setup.cfg)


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
