"""Learning on two machines: ``aibo-gait learn --part robots`` in one network namespace,
``--part manager`` in another, joined by a veth pair (test/netns.py), DDS over UDPv4 on
that link only: ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``, one explicit ``ROS_DOMAIN_ID``,
``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` (shared memory ignores network namespaces and would
carry the traffic past the link). The history is compared with the committed one-machine
history of the same seed (test_learn.FIXTURE).
"""
from __future__ import annotations

import csv
import math
import os
import re
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

import harness
import netns

AIBO_GAIT = Path(sys.executable).parent / 'aibo-gait'
EVALUATIONS = 3
SMALL = ['--max-evaluations', str(EVALUATIONS), '--no-final']
#: the committed history of `aibo-gait learn --max-evaluations 20 --seed 0` on one machine
FIXTURE = Path(__file__).resolve().parents[1] / 'fixtures' / 'learn-seed0-20.csv'
#: s; the two parts end in 12-20 s here
TIMEOUT = 300.0
#: bytes of float64 in one frame of a SensorBatch of the simulated ERS-7: its stamp (8 bytes),
#: 12 joint angles, the acceleration (3), the true pose (7) and twist (3)
SENSOR_FRAME_BYTES = 8 + 8 * (12 + 3 + 7 + 3)


@dataclass
class TwoMachineRun:
    machines: netns.NetnsPair
    robots: harness.NodeProcess
    manager: harness.NodeProcess
    out: Path
    domain_id: int
    seconds: float                  # wall time until both parts had exited
    traffic: dict[str, dict[str, int]]   # per part: veth counters grown during the run


@pytest.fixture(scope='module')
def machines():
    """Two namespaces joined by a veth pair, deleted afterwards (also on failure)."""
    with netns.pair_or_skip() as pair:
        yield pair


def _start(cmd: list[str], env: dict[str, str], log_path: Path, cwd: Path) -> harness.NodeProcess:
    log = open(log_path, 'w')
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=env, cwd=cwd, start_new_session=True)
    return harness.NodeProcess(log_path.stem, proc, log_path, log)


def _grown(before: dict[str, int], after: dict[str, int]) -> dict[str, int]:
    return {k: after[k] - before[k] for k in before}


@pytest.fixture(scope='module')
def run(machines, tmp_path_factory):
    """The robots part in namespace 0, the manager part in namespace 1; every process stopped
    afterwards."""
    out = tmp_path_factory.mktemp('multi_machine')
    lease = harness.lease_domain()
    procs: list[harness.NodeProcess] = []
    try:
        env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
                   ROS_DOMAIN_ID=str(lease.domain_id), FASTDDS_BUILTIN_TRANSPORTS='UDPv4',
                   PYTHONUNBUFFERED='1')
        env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
        before = [machines.counters(i) for i in (0, 1)]
        t0 = time.monotonic()
        robots = _start(machines.command(0, [str(AIBO_GAIT), 'learn', '--part', 'robots',
                                             '--out-dir', str(out / 'robots'), *SMALL]),
                        env, out / 'robots.log', out)
        manager = _start(machines.command(1, [str(AIBO_GAIT), 'learn', '--part', 'manager',
                                              '--out-dir', str(out / 'manager'), *SMALL]),
                         env, out / 'manager.log', out)
        procs += [robots, manager]
        seconds = math.nan
        deadline = time.monotonic() + TIMEOUT
        while time.monotonic() < deadline and any(p.alive() for p in procs):
            if math.isnan(seconds) and not robots.alive() and not manager.alive():
                seconds = time.monotonic() - t0
            time.sleep(0.2)
        if math.isnan(seconds) and not robots.alive() and not manager.alive():
            seconds = time.monotonic() - t0
        after = [machines.counters(i) for i in (0, 1)]
        yield TwoMachineRun(machines, robots, manager, out, lease.domain_id, seconds,
                            {'robots': _grown(before[0], after[0]),
                             'manager': _grown(before[1], after[1])})
    finally:
        for p in procs:
            p.stop()
        lease.release()


def _history(path: Path) -> list[dict[str, str]]:
    with open(path if path.suffix == '.csv' else path / 'history.csv', newline='') as f:
        return list(csv.DictReader(f))


def _output(p: harness.NodeProcess) -> str:
    return f'--- {p.name}:\n{p.output()[-3000:]}'


def test_both_parts_finish_the_budget(run):
    """The manager part's history holds the three evaluations with finite fitness; the robots
    part exits 0 on the manager's status, the manager part after its loop; both say which
    part and which DDS settings they run."""
    assert not math.isnan(run.seconds), (
        f'not finished in {TIMEOUT} s\n' + _output(run.robots) + _output(run.manager))
    print(f'two parts: {run.seconds:.1f} s; veth traffic {run.traffic}')
    for p in (run.robots, run.manager):
        assert p.proc.returncode == 0, _output(run.robots) + _output(run.manager)
    rows = [r for r in _history(run.out / 'manager') if r['outcome'] == 'told']
    assert [r['gait_id'] for r in rows] == [f'learn-s0/g0/i{i}/a0' for i in range(EVALUATIONS)]
    assert all(math.isfinite(float(r['fitness'])) and float(r['fitness']) > 0 for r in rows)
    assert not (run.out / 'robots' / 'history.csv').exists()     # results live with the manager
    dds = f'DDS: ROS_DOMAIN_ID={run.domain_id}, discovery SUBNET'
    robots, manager = run.robots.output(), run.manager.output()
    assert 'part robots: 5 nodes' in robots and dds in robots
    assert f'budget of {EVALUATIONS} evaluations reached' in robots
    assert 'part manager: 1 nodes' in manager and dds in manager
    assert f'eval {EVALUATIONS}/{EVALUATIONS}' in manager


def test_two_machines_learn_what_one_machine_learns(run):
    """Every part builds the whole graph from the same options and starts its own nodes, so
    seeds, namespaces and start poses are the one-machine run's: the same history (bar the
    wall-clock column) as the committed one-machine history of the same seed, row for row."""
    def without_time(rows):
        return [{k: v for k, v in r.items() if k != 'time'} for r in rows]
    got = without_time(_history(run.out / 'manager'))
    assert len(got) == EVALUATIONS
    assert got == without_time(_history(FIXTURE))[:EVALUATIONS]


def test_the_traffic_went_over_the_veth(run):
    """The two parts talked over the veth pair: the manager's monitor counted F frames of
    ground truth from the robots' namespace (its ground_truth.csv), each frame carrying at
    least SENSOR_FRAME_BYTES in the robot's sensor_batch, so at least F x 208 bytes left the
    robots' end and reached the manager's. Measured here: ~2500 frames published, ~1600 of
    them in the evaluations' windows, 1.7 MB in ~2750 packets from the robots (a
    sensor_batch and a step_phase_batch per 4 frames, heartbeats, the fitness reports) and
    ~830 back (the gaits, the status once a second, acknowledgements); the packet bounds
    leave a factor 5-8 for batches packed together under load."""
    with open(run.out / 'manager' / 'ground_truth.csv', newline='') as f:
        frames = sum(int(r['frames']) for r in csv.DictReader(f))
    assert frames > 0
    robots, manager = run.traffic['robots'], run.traffic['manager']
    assert robots['tx_bytes'] >= frames * SENSOR_FRAME_BYTES, run.traffic
    assert manager['rx_bytes'] >= frames * SENSOR_FRAME_BYTES, run.traffic
    assert robots['tx_packets'] >= 500 and manager['rx_packets'] >= 500, run.traffic
    assert robots['rx_packets'] >= 100 and manager['tx_packets'] >= 100, run.traffic


def test_each_namespace_has_only_lo_and_its_veth_end(run):
    """Neither part could reach anything but the other: each namespace holds its loopback and
    its end of the pair, no other device, and neither end is in this machine's namespace."""
    m = run.machines
    for i in (0, 1):
        assert sorted(m.links(i)) == sorted(['lo', m.veths[i]])
    with open('/proc/net/dev') as f:
        host = {line.split(':')[0].strip() for line in f.readlines()[2:]}
    assert not host & set(m.veths)


def _learn_cli(*args: str, env: dict[str, str]) -> subprocess.CompletedProcess:
    return subprocess.run([str(AIBO_GAIT), 'learn', *args], capture_output=True, text=True,
                          timeout=120, env=env, cwd='/')


def test_a_part_without_ros_domain_id_is_refused(tmp_path):
    """Without ROS_DOMAIN_ID each aibo-gait picks a domain of its own, so parts on two
    machines would never meet: a part other than all is refused with one line, before any
    node or results folder."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    out = tmp_path / 'run'
    r = _learn_cli('--part', 'manager', '--out-dir', str(out), env=env)
    assert r.returncode == 1
    err = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(err) == 1 and err[0].startswith(
        'aibo-gait learn: --part manager needs ROS_DOMAIN_ID set'), r.stderr
    assert not out.exists()


def test_a_robot_beyond_the_robots_is_refused(tmp_path, domain_id):
    """--part robot3 --robots 2: one line naming the parts there are."""
    env = harness.ros_env(domain_id)
    r = _learn_cli('--part', 'robot3', '--robots', '2', '--out-dir', str(tmp_path / 'r'),
                   env=env)
    assert r.returncode == 1
    err = [line for line in r.stderr.splitlines() if line.strip()]
    assert err == ["aibo-gait learn: part must be all, manager, robots or robot1..robot2 "
                   "(robots is 2), got 'robot3'"]


def test_a_robots_part_stops_when_the_manager_leaves(tmp_path, domain_id):
    """Both parts on this machine's loopback (LOCALHOST: parts on one machine meet): the
    manager part stopped with Ctrl-C after an evaluation keeps its checkpoint (130); the robots
    part, with no evolution/status publisher left, stops its nodes and exits 1 about
    MANAGER_GONE (10 s) later."""
    env = harness.ros_env(domain_id)
    # a budget the run cannot reach before the test stops the manager (20 evaluations took
    # 8 s at 16x real time and ended the run first)
    common = ['--max-evaluations', '200', '--population-size', '3', '--no-final']
    robots = _start([str(AIBO_GAIT), 'learn', '--part', 'robots', '--out-dir',
                     str(tmp_path / 'robots'), *common], env, tmp_path / 'robots.log', tmp_path)
    manager = _start([str(AIBO_GAIT), 'learn', '--part', 'manager', '--out-dir',
                      str(tmp_path / 'manager'), *common], env, tmp_path / 'manager.log',
                     tmp_path)
    try:
        # the first evaluation told, whichever count the robots part prints first (it shows
        # the manager's status as it polls it, and the count may go from 0 straight to 2)
        told_one = re.compile(r'eval [1-9][0-9]*/200')
        deadline = time.monotonic() + TIMEOUT
        while (not told_one.search(robots.output()) and robots.alive()
               and time.monotonic() < deadline):
            time.sleep(0.05)
        assert told_one.search(robots.output()), _output(robots)
        assert 'only parts on this machine meet' in robots.output()
        assert manager.stop() == 130, _output(manager)
        assert (tmp_path / 'manager' / 'checkpoint.json').is_file()
        robots.proc.wait(120)
        assert robots.proc.returncode == 1, _output(robots)
        assert 'the evolution manager left after' in robots.output()
    finally:
        robots.stop()
        manager.stop()
