"""DDS stays on loopback: nothing the project runs reaches the machine's network, and no DDS
socket it opens listens on anything but 127.0.0.1 (config/dds/loopback.xml)."""
from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import bound_sockets
import harness
import netcapture
import netns

HERE = Path(__file__).resolve().parent
AIBO_GAIT = Path(sys.prefix) / 'bin' / 'aibo-gait'
#: the node executables of a one-robot learn graph (setup.py's NODES)
LEARN_NODES = ('sensor_bridge', 'walking_engine', 'odometry_estimator', 'fitness_assessor',
               'evolution_manager', 'motion_requester')
#: fewest UDP sockets of a Fast DDS participant: its discovery (metatraffic) unicast port, its
#: data (user) unicast port and a sending socket. A listing that finds fewer in a process
#: holding a participant does not see its sockets.
PARTICIPANT_SOCKETS = 3
#: s; the first evaluation of a learn run is told 5-10 s after the start here
TIMEOUT = 120.0


def test_nodes_send_no_dds_packet_off_loopback(ros, start_node, tmp_path):
    """Two processes exchanging every interface send no RTPS/multicast off loopback.

    Control: the same filter on loopback must see the RTPS traffic, so a broken filter
    fails the test instead of passing it silently."""
    reason = netcapture.available()
    if reason:
        pytest.skip(reason)
    with netcapture.Capture(tmp_path / 'pcap') as cap, \
            netcapture.Capture(tmp_path / 'lo', ['lo']) as control:
        assert all(cap.listening().values()) and control.listening()['lo'], cap.listening()
        pub = start_node([sys.executable, str(HERE / 'publish_samples.py')], name='publisher')
        start_node('motion_requester')
        from aibo_gait_ros.msg import StepOdometry
        from geometry_msgs.msg import Twist
        node = ros.node('loopback_listener')
        odo, cmd = [], []
        node.create_subscription(StepOdometry, 'samples/StepOdometry', odo.append, 10)
        node.create_subscription(Twist, 'cmd_vel', cmd.append, 10)
        assert ros.spin_until(lambda: len(odo) > 10 and len(cmd) > 10, 30.0), pub.output()
        ros.spin_for(3.0)          # discovery announcements repeat; give them time
    assert len(control.packets()['lo']) > 10, 'the RTPS filter saw no loopback traffic'
    leaked = {i: p for i, p in cap.packets().items() if p}
    assert not leaked, f'DDS packets off loopback: {leaked}'


def _start(cmd: list[str], env: dict[str, str], log: Path) -> harness.NodeProcess:
    out = open(log, 'w')
    proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=env, cwd=log.parent, start_new_session=True)
    return harness.NodeProcess(log.stem, proc, log, out)


def _node_pids(root: int) -> dict[str, int]:
    """executable name -> pid of every package node below ``root`` (their command lines run
    <prefix>/lib/aibo_gait_ros/<name>)."""
    out = {}
    for pid in bound_sockets.descendants(root):
        m = re.search(r'/lib/aibo_gait_ros/(\w+)', bound_sockets.command_line(pid))
        if m:
            out[m.group(1)] = pid
    return out


def _wait(predicate, what: str, proc: harness.NodeProcess) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not predicate():
        assert proc.alive() and time.monotonic() < deadline, f'{what}:\n{proc.output()[-3000:]}'
        time.sleep(0.1)


def _sockets(pids: dict[str, int]) -> dict[str, list[bound_sockets.BoundSocket]]:
    return {name: bound_sockets.ip_sockets(pid) for name, pid in pids.items()}


def test_every_dds_socket_of_a_learn_run_is_bound_to_loopback(ros, domain_id, tmp_path):
    """During `aibo-gait learn` (after its first evaluation: discovery done, data flowing)
    every UDP and TCP socket of the CLI process (the learn monitor's participant), of each of
    its six node processes and of this test process's own participant is bound to 127.0.0.1.

    Control: each of those processes holds a participant, so the listing must find at least
    PARTICIPANT_SOCKETS UDP sockets in every one; a listing that saw nothing fails."""
    ros.node('loopback_probe')                      # this process's participant
    env = harness.ros_env(domain_id)
    cli = _start([str(AIBO_GAIT), 'learn', '--max-evaluations', '100', '--no-final',
                  '--out-dir', str(tmp_path / 'run')], env, tmp_path / 'learn.log')
    try:
        _wait(lambda: re.search(r'eval [1-9]', cli.output()), 'no evaluation told', cli)
        pids = {'aibo-gait': cli.proc.pid, **_node_pids(cli.proc.pid), 'test': os.getpid()}
        listed = _sockets(pids)
        assert cli.alive(), cli.output()[-3000:]
    finally:
        cli.stop()
    assert sorted(pids) == sorted([*LEARN_NODES, 'aibo-gait', 'test'])
    assert 'sockets on 127.0.0.1 only' in cli.output(), cli.output()[:2000]
    seen = {name: sum(s.table == 'udp' for s in socks) for name, socks in listed.items()}
    assert all(n >= PARTICIPANT_SOCKETS for n in seen.values()), seen
    off = [str(s) for socks in listed.values() for s in socks if not s.loopback]
    assert not off, f'DDS sockets not on loopback: {off}'


def test_the_listing_sees_sockets_off_loopback(domain_id, tmp_path):
    """The listing reads what the kernel has: a UDP socket bound to 0.0.0.0 and a TCP one
    listening on ::1 in this process appear with their address, port and state; and a node
    started directly with plain discovery LOCALHOST (no loopback profile: the user's DDS
    settings, as `ros2 run` keeps them) shows rmw_fastrtps_cpp's own sockets on 0.0.0.0 —
    what the loopback test would fail on."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
        udp.bind(('0.0.0.0', 0))
        mine = {(s.table, s.local, s.port, s.state, s.loopback)
                for s in bound_sockets.ip_sockets(os.getpid())}
        assert ('udp', '0.0.0.0', udp.getsockname()[1], 'udp', False) in mine, mine
    if socket.has_ipv6:
        with socket.socket(socket.AF_INET6, socket.SOCK_STREAM) as tcp:
            try:
                tcp.bind(('::1', 0))
            except OSError:
                tcp = None                          # IPv6 disabled on this machine
            if tcp is not None:
                tcp.listen()
                mine = {(s.table, s.local, s.port, s.state, s.loopback)
                        for s in bound_sockets.ip_sockets(os.getpid())}
                assert ('tcp6', '::1', tcp.getsockname()[1], 'LISTEN', True) in mine, mine
    env = harness.ros_env(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('FASTRTPS_DEFAULT_PROFILES_FILE', None)
    node = _start([str(harness.executable('motion_requester'))], env,
                  tmp_path / 'motion_requester.log')
    try:
        _wait(lambda: sum(s.table == 'udp' for s in bound_sockets.ip_sockets(node.proc.pid))
              >= PARTICIPANT_SOCKETS, 'no participant sockets', node)
        time.sleep(1.0)                             # its sending sockets open with discovery
        listed = bound_sockets.ip_sockets(node.proc.pid)
    finally:
        node.stop()
    assert any(s.local == '0.0.0.0' for s in listed), [str(s) for s in listed]


@pytest.mark.parametrize('given, applied, expected', [
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}, True, 'profile'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}, False, 'SUBNET'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'OFF'}, False, 'OFF'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT'}, False, 'SYSTEM_DEFAULT'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
      'FASTRTPS_DEFAULT_PROFILES_FILE': '/etc/my_dds.xml'}, False, 'LOCALHOST'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
      'FASTDDS_DEFAULT_PROFILES_FILE': '/etc/my_dds.xml'}, False, 'LOCALHOST'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_STATIC_PEERS': '10.0.0.7'},
     False, 'LOCALHOST'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'ROS_DISCOVERY_SERVER': '10.0.0.7:11811'},
     False, 'LOCALHOST'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST', 'RMW_IMPLEMENTATION': 'rmw_cyclonedds_cpp'},
     False, 'LOCALHOST'),
    # the profile inherited from an outer aibo-gait: kept, or given up for the user's SUBNET
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT', 'FASTRTPS_DEFAULT_PROFILES_FILE': None},
     True, 'profile'),
    ({'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET', 'FASTRTPS_DEFAULT_PROFILES_FILE': None},
     False, 'SUBNET'),
])
def test_the_loopback_profile_applies_with_localhost_and_no_dds_settings_of_the_users(
        given, applied, expected, tmp_path, monkeypatch):
    """cli.apply_loopback_profile: with discovery LOCALHOST and nothing else of the user's the
    processes get the profile and SYSTEM_DEFAULT (rmw_fastrtps_cpp then leaves the
    participant to the profile); any other range, a profile file, static peers, a discovery
    server or another RMW are the user's settings and stay exactly as given. (None: the
    package's own profile.)"""
    from aibo_gait_ros.cli import apply_loopback_profile, loopback_profile
    monkeypatch.chdir(tmp_path)                 # no DEFAULT_FASTRTPS_PROFILES.xml here
    ours = str(loopback_profile())
    env = {k: (ours if v is None else v) for k, v in given.items()}
    before = dict(env)
    assert apply_loopback_profile(env) is applied
    if expected == 'profile':
        assert env == {**before, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SYSTEM_DEFAULT',
                       'FASTRTPS_DEFAULT_PROFILES_FILE': ours}
    elif before.get('FASTRTPS_DEFAULT_PROFILES_FILE') == ours:
        assert env == {k: v for k, v in before.items() if k != 'FASTRTPS_DEFAULT_PROFILES_FILE'}
    else:
        assert env == before and env['ROS_AUTOMATIC_DISCOVERY_RANGE'] == expected


def test_a_default_profiles_file_in_the_working_directory_is_the_users(tmp_path, monkeypatch):
    """Fast DDS also loads DEFAULT_FASTRTPS_PROFILES.xml from the working directory: with one
    there the loopback profile is not applied."""
    from aibo_gait_ros.cli import apply_loopback_profile
    (tmp_path / 'DEFAULT_FASTRTPS_PROFILES.xml').write_text('<profiles/>\n')
    monkeypatch.chdir(tmp_path)
    env = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    assert apply_loopback_profile(env) is False
    assert env == {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}


@pytest.fixture
def machine():
    """A network namespace with lo and one veth end (test/netns.py), deleted afterwards."""
    with netns.pair_or_skip() as pair:
        yield pair


def _environ(pid: int) -> dict[str, str]:
    raw = Path(f'/proc/{pid}/environ').read_bytes().split(b'\0')
    return dict(item.decode().split('=', 1) for item in raw if b'=' in item)


def test_a_subnet_part_keeps_the_users_dds_settings(machine, tmp_path):
    """`aibo-gait learn --part manager` with the user's ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
    (in a network namespace of its own: SUBNET discovery multicasts on every interface), from
    an environment that holds the loopback profile (this suite's): its node is started with
    SUBNET and no profile file, the CLI (its learn monitor) and the node bind Fast DDS's
    sockets on 0.0.0.0 as without aibo-gait, and the CLI says discovery SUBNET with no word
    of 127.0.0.1."""
    assert os.environ.get('FASTRTPS_DEFAULT_PROFILES_FILE')     # the suite's loopback profile
    lease = harness.lease_domain()
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='SUBNET',
               ROS_DOMAIN_ID=str(lease.domain_id), PYTHONUNBUFFERED='1')
    cli = _start(machine.command(0, [str(AIBO_GAIT), 'learn', '--part', 'manager',
                                     '--max-evaluations', '1', '--no-final',
                                     '--out-dir', str(tmp_path / 'run')]),
                 env, tmp_path / 'manager.log')
    try:
        def manager_pid() -> int | None:
            for pid in bound_sockets.descendants(cli.proc.pid):
                if 'lib/aibo_gait_ros/evolution_manager' in bound_sockets.command_line(pid):
                    return pid
            return None

        _wait(lambda: (manager_pid() is not None and sum(
            s.table == 'udp' for s in bound_sockets.ip_sockets(manager_pid()))
            >= PARTICIPANT_SOCKETS), 'no evolution_manager participant', cli)
        pid = manager_pid()
        cli_pid = next(p for p in bound_sockets.descendants(cli.proc.pid)
                       if 'bin/aibo-gait' in bound_sockets.command_line(p))
        _wait(lambda: sum(s.table == 'udp' for s in bound_sockets.ip_sockets(cli_pid))
              >= PARTICIPANT_SOCKETS, 'no participant in the CLI (learn monitor)', cli)
        node_env = _environ(pid)          # as the CLI started it (the CLI's own is as given)
        listed = {'aibo-gait': bound_sockets.ip_sockets(cli_pid),
                  'evolution_manager': bound_sockets.ip_sockets(pid)}
    finally:
        cli.stop()
        lease.release()
    assert node_env.get('ROS_AUTOMATIC_DISCOVERY_RANGE') == 'SUBNET'
    assert 'FASTRTPS_DEFAULT_PROFILES_FILE' not in node_env
    for name, socks in listed.items():
        assert any(s.local == '0.0.0.0' for s in socks), (name, [str(s) for s in socks])
    dds = [line for line in cli.output().splitlines() if 'DDS:' in line]
    assert dds == [f'  DDS: ROS_DOMAIN_ID={lease.domain_id}, discovery SUBNET'], cli.output()
