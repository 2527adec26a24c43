"""Fuzzing surfaces of every topic a node subscribes to, and of ``fitness_assessor/pause``.

The real nodes run as processes in a ROS domain of their own (leased from the test suite's
pool, discovery on loopback), each group of nodes in its own namespace, so that the fuzzer
alone decides what each node reads. The robot's nodes run on sim time, as in the learn graph:
the fuzzer publishes their ``clock`` with the valid traffic, the robot's time that their time
sanity (``stamp_horizon``) judges stamps against.

===========  =======================================  ==========================================
namespace    nodes                                    topics fuzzed
===========  =======================================  ==========================================
fz_batch     odometry_estimator, fitness_assessor     sensor_batch, step_phase_batch,
             (input batch; the odometry's steps go    step_odometry, back_switch/edge, and the
             to the assessor as in the learn graph)   service fitness_assessor/pause
fz_frames    the same two with input frames           joint_states, foot_contacts, step_phase,
                                                      imu
fz_engine    walking_engine (hold_for_next_gait)      sensor_batch, cmd_vel, gait_parameters,
                                                      fitness, fitness/progress
fz_manager   evolution_manager                        fitness
fz_bridge    sensor_bridge (sim, accelerated)         joint_command_batch, joint_commands
fz_clock     motion_requester (use_sim_time)          clock
===========  =======================================  ==========================================

Each group walks valid traffic through its nodes — a simulated walk of the ERS-7 start gait
(``core.trial``) for the odometry and the assessor, sensor batches the engine answers, fitness
reports the manager tells, commands the bridge steps, a clock the requester's timer runs on —
and interleaves the malformed inputs with it: typed messages with NaN, inf, huge or negative
values, arrays of the wrong length, unknown or duplicate names, stamps far in the future or
the past or with nanoseconds beyond a second, forged reports and steps of gaits never walked,
pause calls in and out of order, and raw CDR bytes (``Publisher.publish`` of ``bytes``) cut
short, with oversized counts and lengths, a wrong encapsulation header, bad UTF-8 or a string
without its NUL. Never an empty payload: Fast DDS then stalls the sending writer's reliable
stream, and the node never sees it.

Every input is judged by what its node does with it, run in this process on the bytes the
node receives (Fast DDS pads a payload to a multiple of 4 bytes): the raw reader
(:class:`~aibo_gait_ros.cdr.CdrReader`), the conversion and the time sanity for the raw-read
topics; rclpy's deserializer (rmw_fastrtps drops what it cannot read, and reads bad UTF-8 as
U+FFFD), then the conversion and the time sanity, for the typed ones; the manager's own line
for each report it ignores. A refusal must be one clear line (``rejected``); the rest is taken
as valid (``accepted``). Then the nodes must show that nothing else happened:

- every node process is alive, its log holds no traceback, and every warning or error in it
  is one line (rmw's "sequence size exceeds remaining buffer" and rcutils' block for a dropped
  sample excepted: rmw prints them, unthrottled, for every sample it drops);
- it still serves the valid traffic correctly, checked after every round of inputs: the
  odometry's steps and the assessor's reports are the core's (``OdometryEstimator``,
  ``FitnessAssessor``) on the valid traffic alone, bit for bit, also after the pause calls;
  the engine answers every valid batch with valid targets, the valid requests and gaits only,
  and its two holds still work; the manager tells the optimizer exactly the valid reports
  (``history.csv``) and dispatches at their stamps + handoff_delay; the bridge steps every
  valid command and counts exactly the commands it refused; the requester's timer publishes
  the scenario's request on the valid clock;
- its resident memory (``VmRSS``) after the inputs exceeds the one after the warm-up by less
  than :data:`RSS_GROWTH_MIB`.

Inputs are paced so that none is lost to a queue: a round holds fewer inputs than half the
reader's queue and ends with a valid message whose answer shows that the node has read
everything before it (the same writer, so in order). The depth-1 readers (the engine's
``gait_parameters`` and ``fitness/progress``, the requester's ``/clock``) get one input per
round: a gait is acknowledged by the engine's log line for it, the others by the answer to
valid traffic published after them.

A failed check counts as one failure, naming the inputs since the last passed check (those
stamped far ahead first), and ends its group: the state it left cannot be compared further.
"""
from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
import os
import random
import re
import signal
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile, QoSReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.time import Time as RosTime
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Header
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from aibo_gait_ros.bench._domains import leased_domain
from aibo_gait_ros.bench._fuzzing import FuzzCount, Surface, clear_message
from aibo_gait_ros.cdr import CdrError, CdrReader
from aibo_gait_ros.conversions import (BATCH_STAMP_FIELDS, FOOT_CONTACTS_FIELDS, IMU_FIELDS,
                                       JOINT_STATE_FIELDS, STEP_PHASE_BATCH_FIELDS,
                                       STEP_PHASE_FIELDS, EngineMessages, InputMessageError,
                                       batch_stamps_ns, check_batch_stamps, float_to_stamp,
                                       foot_contacts_to_bools, gait_to_msg,
                                       imu_to_acceleration, joint_state_to_angles,
                                       joint_trajectory_to_commands, msg_to_gait,
                                       msg_to_step_result, sensor_batch_accelerations,
                                       sensor_batch_angles, sensor_batch_contacts,
                                       sensor_batch_stamps, stamp_to_float,
                                       step_phase_batch_to_samples, step_phase_msg,
                                       step_phase_to_sample, time_to_ns, twist_to_array)
from aibo_gait_ros.core.bridge.pacing import START_TIME
from aibo_gait_ros.core.errors import AiboGaitError
from aibo_gait_ros.core.evolution import run_files
from aibo_gait_ros.core.fitness.assessor import FitnessAssessor
from aibo_gait_ros.core.fitness.config import FitnessConfig, fitness_odometry_for
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.feet import HindFeet
from aibo_gait_ros.core.odometry.forearm import Forearms
from aibo_gait_ros.core.paths import config_dir, default_gait
from aibo_gait_ros.core.requests import as_fast_as_possible
from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS, load_robot
from aibo_gait_ros.core.robot.joints import validate_command, validate_commands
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.schema import load_gait
from aibo_gait_ros.core.sim import standing_pose
from aibo_gait_ros.core.trial.walk import run_trial
from aibo_gait_ros.learn.graph import NodeSpec
from aibo_gait_ros.learn.supervisor import executable_path
from aibo_gait_ros.msg import (BackSwitchEdge, FitnessProgress, FitnessReport, FootContacts,
                               GaitParameters, SensorBatch, StepOdometry, StepPhase,
                               StepPhaseBatch)

#: MiB a node's VmRSS may grow from the end of its warm-up to the end of its inputs: measured
#: 0.2–4 MiB for 1,000 inputs a surface (the allocator's and the logs' first use) and 0.2–14.4
#: MiB for 20,000 (the most: the batch assessor's step results, filled with forged ones to their
#: bound of 4,096); a node that kept a kilobyte of every input would grow by 20 MiB per 20,000.
RSS_GROWTH_MIB = 24.0
#: s a check waits for an answer before it counts as a failure
ANSWER_TIMEOUT = 5.0
#: the simulated walk (s), long enough for one fitness report (transition + assess below)
WALK_SECONDS = 6.0
TRANSITION, ASSESS = 0.5, 2.0
#: the walk's first stamp (s): far-past stamps lie before it
WALK_START = 100.0
#: s: the least a far-future stamp lies ahead of the robot's time (2^31 − 1 s, the most a
#: builtin_interfaces/Time holds, is one of them)
FAR_FUTURE = 3600.0
#: s: every node's stamp_horizon, the time sanity (a stamp further ahead of the node clock, the
#: bridge's newest frame, is refused)
STAMP_HORIZON = 5.0
#: what rmw_fastrtps' typesupport prints (unthrottled, to stderr) for a sample it drops, besides
#: rcutils' "error state is being overwritten" block between ``>>> [rcutils|`` and ``<<<``
RMW_DROP_LINES = ('sequence size exceeds remaining buffer',
                  # rclpy's note when a node's last log line comes as its context shuts down
                  "Failed to publish log message to rosout: publisher's context is invalid, at "
                  '/project/src/rcl/publisher.c:423')

# --------------------------------------------------------------------------------------------
# Processes in a domain of their own
# --------------------------------------------------------------------------------------------

# the test suite's pool (bench._domains): a bench run and the tests never share a domain


def node_env(domain_id: int) -> dict[str, str]:
    """The environment of a node process: this process's DDS settings (``aibo-gait`` and the
    suite give it the package's loopback profile, every socket on 127.0.0.1), or else
    discovery on this machine; and the leased domain."""
    env = dict(os.environ)
    profile = env.get('FASTRTPS_DEFAULT_PROFILES_FILE')
    if not (profile and Path(profile).resolve() == (config_dir() / 'dds' /
                                                    'loopback.xml').resolve()):
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('FASTDDS_BUILTIN_TRANSPORTS', 'UDPv4')
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env['PYTHONUNBUFFERED'] = '1'
    return env


class NodeProc:
    """One node process started as ``ros2 run`` would, its output in a log file."""

    def __init__(self, spec: NodeSpec, workdir: Path, env: dict[str, str]) -> None:
        self.label = spec.label
        params = workdir / spec.params_file_name()
        params.write_text(spec.params_yaml())
        self.log_path = workdir / (spec.label.replace('/', '__') + '.log')
        self._log = open(self.log_path, 'w')
        self.popen = subprocess.Popen(
            [str(executable_path(spec.executable)), '--ros-args', *spec.ros_args(params)],
            stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env,
            cwd=workdir, start_new_session=True)
        self._read = 0
        self.rss_warm: int | None = None
        self.rss_final: int | None = None

    def alive(self) -> bool:
        return self.popen.poll() is None

    def rss_kib(self) -> int | None:
        with contextlib.suppress(OSError):
            for line in Path(f'/proc/{self.popen.pid}/status').read_text().splitlines():
                if line.startswith('VmRSS:'):
                    return int(line.split()[1])
        return None

    def text(self) -> str:
        with contextlib.suppress(OSError):
            return self.log_path.read_text(errors='replace')
        return ''

    def new_lines(self) -> list[str]:
        """The complete log lines written since the last call."""
        with contextlib.suppress(OSError), open(self.log_path, 'rb') as f:
            f.seek(self._read)
            data = f.read()
            end = data.rfind(b'\n') + 1
            self._read += end
            return data[:end].decode(errors='replace').splitlines()
        return []

    def stop(self, timeout: float = 10.0) -> int | None:
        """SIGINT (rclpy's clean shutdown; the bridge logs its counts), then SIGKILL."""
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGKILL, 3.0)):
            if not self.alive():
                break
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.popen.pid, sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.popen.wait(wait)
        self._log.close()
        return self.popen.returncode


def log_problems(text: str, allowed: Sequence[str] = ()) -> list[str]:
    """What in a node's log is not a clear one-line message: tracebacks, warnings or errors of
    more than one line, output that is not a ROS log line, a callback's unexpected exception
    (nodes.common.InputGuard names the type of one that is not the package's own; ``allowed``:
    the types a group expects, rclpy's own ValueError for a /clock stamp)."""
    out = []
    lines = text.splitlines()
    block = False
    for i, line in enumerate(lines):
        # rcl's report of a sample rmw could not deserialize: a block of lines from rcutils
        if line.startswith('>>> [rcutils|error_handling.c'):
            block = True
        if block:
            block = line != '<<<'
            continue
        if 'Traceback' in line:
            out.append(f'traceback: {" | ".join(lines[i + 1:i + 40])[-300:]}')
            break
        m = re.match(r'\[(INFO|WARN|ERROR|FATAL|DEBUG)\] \[[0-9.]+\] \[[^\]]*\]: (.*)', line)
        if m is None:
            if line.strip() and line.strip() not in RMW_DROP_LINES:
                out.append(f'not a one-line ROS log message: {line[:200]!r}')
            continue
        level, message = m.groups()
        if level in ('WARN', 'ERROR', 'FATAL') and not clear_message(message):
            out.append(f'unclear {level}: {message[:200]!r}')
        g = re.search(r'dropped a message: ([A-Za-z_]+Error|[A-Za-z_]+Exception): ', message)
        if g and g.group(1) not in ('InputMessageError', 'CdrError', *allowed):
            out.append(f'a callback raised {g.group(1)} on its input: {message[:240]}')
    return out[:5]


# --------------------------------------------------------------------------------------------
# Raw CDR corruptions
# --------------------------------------------------------------------------------------------

_PRIM_SIZES = {'boolean': 1, 'byte': 1, 'octet': 1, 'char': 1, 'uint8': 1, 'int8': 1,
               'uint16': 2, 'int16': 2, 'uint32': 4, 'int32': 4, 'uint64': 8, 'int64': 8,
               'float': 4, 'double': 8, 'float32': 4, 'float64': 8}
_SEQ = re.compile(r'^sequence<(.+?)(?:,\s*\d+)?>$')
_ARRAY = re.compile(r'^(.+)\[(\d+)\]$')


def cdr_spans(msg: Any) -> tuple[list[int], list[tuple[int, int]]]:
    """Where in ``serialize_message(msg)`` the sequence counts and string lengths lie (byte
    offsets of their uint32), and each string's characters (start, end), in XCDR1."""
    counts: list[int] = []
    strings: list[tuple[int, int]] = []
    o = 0                                   # offset in the body (after the 4-byte header)

    def align(n: int) -> None:
        nonlocal o
        o += -o % n

    def value(typ: str, v: Any) -> None:
        nonlocal o
        if typ in _PRIM_SIZES:
            align(_PRIM_SIZES[typ])
            o += _PRIM_SIZES[typ]
        elif typ.startswith('string'):
            align(4)
            counts.append(4 + o)
            raw = v.encode('utf-8')
            strings.append((8 + o, 8 + o + len(raw)))
            o += 4 + len(raw) + 1
        elif m := _SEQ.match(typ):
            align(4)
            counts.append(4 + o)
            o += 4
            for x in v:
                value(m.group(1), x)
        elif m := _ARRAY.match(typ):
            for x in v:
                value(m.group(1), x)
        else:
            for name, t in v.get_fields_and_field_types().items():
                value(t, getattr(v, name))
    for name, typ in msg.get_fields_and_field_types().items():
        value(typ, getattr(msg, name))
    return counts, strings


RAW_KINDS = ('truncated', 'oversized count', 'wrong encapsulation', 'bad UTF-8',
             'string without NUL', 'garbage')


def raw_mutant(rng: random.Random, msg: Any, *, fixed_size: bool = False) -> tuple[str, bytes]:
    """One corruption of ``msg``'s CDR bytes (never empty): cut short, a count or length set
    beyond the bytes, an encapsulation header that is not plain little-endian CDR, bad UTF-8
    in a string, a string's NUL overwritten, or random bytes after a valid header.
    ``fixed_size``: the type has a fixed size (Twist, Clock), and Fast DDS refuses to publish
    more bytes than it holds."""
    data = bytearray(serialize_message(msg))
    counts, strings = cdr_spans(msg)
    kinds = list(RAW_KINDS)
    if not counts:
        kinds.remove('oversized count')
    texts = [s for s in strings if s[1] > s[0]]
    if not texts:
        kinds.remove('bad UTF-8')
    if not strings:
        kinds.remove('string without NUL')
    kind = rng.choice(kinds)
    if kind == 'truncated':
        data = data[:rng.randrange(1, len(data))]
    elif kind == 'oversized count':
        at = rng.choice(counts)
        data[at:at + 4] = struct.pack('<I', rng.choice(
            [0x7FFFFFFF, 0xFFFFFFFF, len(data), len(data) // 2 + 1, 1 << 28]))
    elif kind == 'wrong encapsulation':
        data[0:2] = rng.choice([b'\x00\x00', b'\x00\x02', b'\x00\x07', b'\x00\x0a',
                                b'\x01\x01', b'\xff\xff', b'\x00\x11'])
    elif kind == 'bad UTF-8':
        a, b = rng.choice(texts)
        bad = rng.choice([b'\xff', b'\xc3\x28', b'\xed\xa0\x80', b'\xf8\x88\x80\x80\x80',
                          b'\x80'])
        n = min(len(bad), b - a)
        data[a:a + n] = bad[:n]
    elif kind == 'string without NUL':
        _, b = rng.choice(strings)
        data[b] = ord('x')
    else:
        size = rng.randrange(1, len(data) - 3 if fixed_size else 2 * len(data) + 8)
        data = bytearray(data[:4]) + bytearray(rng.randbytes(size))
    return kind, bytes(data)


# --------------------------------------------------------------------------------------------
# The fuzzer's own ROS side
# --------------------------------------------------------------------------------------------

class Driver:
    """The fuzzer's rclpy context, node and executor on the leased domain."""

    def __init__(self, domain_id: int) -> None:
        os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('aibo_gait_fuzzer', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def publisher(self, msg_type, topic: str, *, latched: bool = False):
        qos = QoSProfile(depth=1000, history=QoSHistoryPolicy.KEEP_LAST,
                         reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=(QoSDurabilityPolicy.TRANSIENT_LOCAL if latched
                                     else QoSDurabilityPolicy.VOLATILE))
        return self.node.create_publisher(msg_type, topic, qos)

    def subscribe(self, msg_type, topic: str, *, latched: bool = False) -> list:
        got: list = []
        self.node.create_subscription(msg_type, topic, got.append, _deep_qos(latched))
        return got

    def spin_until(self, predicate: Callable[[], bool], timeout: float = ANSWER_TIMEOUT, *,
                   poll: float = 0.005) -> bool:
        """Spin until ``predicate()`` holds (checked after every callback, and every ``poll``
        s: a condition on a log file) or ``timeout`` s have passed."""
        deadline = time.monotonic() + timeout
        while True:
            if predicate():
                return True
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(poll, left))

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def close(self) -> None:
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def _deep_qos(latched: bool = False):
    return QoSProfile(depth=10000, reliability=QoSReliabilityPolicy.RELIABLE,
                      durability=(QoSDurabilityPolicy.TRANSIENT_LOCAL if latched
                                  else QoSDurabilityPolicy.VOLATILE))


class GroupFailed(Exception):
    """A check of a group failed: its nodes' state cannot be compared any further."""


@dataclass
class Inputs:
    """The inputs of one group, counted per surface, and those since its last passed check:
    the suspects of the next check that fails."""

    counts: dict[str, FuzzCount]
    budget: dict[str, int]
    recent: list[str] = field(default_factory=list)
    #: every input stamped far ahead so far: the suspects of the checks at the end
    ahead: list[str] = field(default_factory=list)

    def wanted(self, surface: str) -> int:
        return self.budget.get(surface, 0)

    def record(self, surface: str, what: str, reason: str | None) -> None:
        """One input handed to a node: ``reason`` is its refusal (None: it is taken). Inputs
        of a surface not fuzzed in this run (a pause call's edge) are not counted."""
        if surface not in self.budget:
            return
        self.budget[surface] -= 1
        count = self.counts[surface]
        if reason is None:
            count.accept()
        elif clear_message(reason):
            count.reject()
        else:
            count.fail(f'{what}: refused without a clear message: {reason[:300]!r}')
        self.recent.append(f'{surface}: {what}')
        if 'far-future' in what:
            self.ahead.append(f'{surface}: {what}')

    def passed(self) -> None:
        """A check passed: the inputs before it did no harm."""
        self.recent.clear()

    def fail(self, surfaces: Iterable[str], check: str) -> None:
        ahead = [r for r in self.recent if 'far-future' in r] or self.ahead
        suspects = (f'{len(self.recent)} inputs since the last good check'
                    + (f'; {len(ahead)} stamped far ahead, the last: {"; ".join(ahead[-3:])}'
                       if ahead else '')
                    + (f'; the last: {"; ".join(self.recent[-3:])}' if self.recent else ''))
        for s in surfaces:
            if s in self.counts:
                self.counts[s].fail(f'{check} ({suspects})')
        raise GroupFailed(check)


def on_the_wire(data: bytes) -> bytes:
    """``data`` as a subscriber in another process receives it: Fast DDS pads a serialized
    payload with zeros to a multiple of 4 bytes (a string cut short may so get its NUL)."""
    return data + b'\x00' * (-len(data) % 4)


def _why(call: Callable[[], Any]) -> str | None:
    """The one-line refusal of ``call`` (None if it returns): what the node's code path says
    about an input."""
    try:
        call()
    except (CdrError, InputMessageError, AiboGaitError) as exc:
        return str(exc) or type(exc).__name__
    except Exception as exc:   # noqa: BLE001 - rclpy's deserializer raises plain errors
        return f'{type(exc).__name__}: {exc}'
    return None


def typed(msg_type, m) -> tuple[str | None, Any]:
    """What a typed subscription's callback gets for ``m`` (a message, or raw bytes that
    rmw_fastrtps deserializes first, as rclpy's deserializer does): (None, the message), or
    (rmw's refusal, None) for bytes it drops."""
    if not isinstance(m, bytes):
        return None, m
    try:
        with _c_stderr_silenced():
            return None, deserialize_message(on_the_wire(m), msg_type)
    except Exception as exc:   # noqa: BLE001 - rclpy raises plain RuntimeErrors
        return f'rmw drops the sample: {" ".join(str(exc).split())[:200]}', None


@contextlib.contextmanager
def _c_stderr_silenced():
    """The typesupport prints a line to the process's stderr for every sample it cannot read
    (the nodes' logs keep theirs): this process's own checks of 20,000 inputs would bury the
    benchmark's table in them."""
    sys.stderr.flush()
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def _odd_stamp(rng: random.Random, now: float):
    """A stamp far in the future or the past of ``now`` (s), or one whose nanoseconds
    overflow: (description, builtin_interfaces/Time)."""
    kind = rng.randrange(5)
    if kind == 0:
        return 'far-future stamp (2^31 - 1 s)', Time(sec=2**31 - 1, nanosec=999_999_999)
    if kind == 1:
        dt = rng.choice([FAR_FUTURE, 10 * FAR_FUTURE, 1e6])
        return f'far-future stamp (+{dt:g} s)', float_to_stamp(now + dt)
    if kind == 2:
        return 'far-past stamp (0 s)', Time(sec=0, nanosec=0)
    if kind == 3:
        return 'negative stamp', Time(sec=-rng.randrange(1, 2**31), nanosec=0)
    return 'nanoseconds beyond a second', Time(sec=int(now), nanosec=rng.randrange(
        1_000_000_000, 2**32))


def _odd_stamps(rng: random.Random, now: float, n: int):
    """``n`` stamps 8 ms apart of one :func:`_odd_stamp` kind: (description, [Time])."""
    what, first = _odd_stamp(rng, now)
    if first.nanosec >= 1_000_000_000:          # keep the overflow: nanoseconds only grow
        ns0 = min(first.nanosec, 2**32 - 1 - n * 8_000_000)
        return what, [Time(sec=first.sec, nanosec=ns0 + 8_000_000 * j) for j in range(n)]
    sec0 = min(first.sec, 2**31 - 2)
    return what, [Time(sec=sec0 + (first.nanosec + 8_000_000 * j) // 1_000_000_000,
                       nanosec=(first.nanosec + 8_000_000 * j) % 1_000_000_000)
                  for j in range(n)]


def _is_future(description: str) -> bool:
    return description.startswith('far-future')


def _odd_float(rng: random.Random) -> float:
    return rng.choice([math.nan, math.inf, -math.inf, 1e300, -1e300, 1e9, -1e9, 1e-320])


# --------------------------------------------------------------------------------------------
# The valid walk and the core's answers to it
# --------------------------------------------------------------------------------------------

@lru_cache(maxsize=2)
def _trial(seconds: float):
    gait = load_gait(config_dir() / 'gaits' / 'ers7_initial.yaml')
    return run_trial('ers7', gait, seconds=seconds, fitness_odometry=(), until_reported=0.0)


@dataclass
class Segment:
    """A walk as a node reads it: stamps (as sent and as received), frames, step phases."""

    stamps: list            # builtin_interfaces/Time per frame
    t: list[float]          # the same, as stamp_to_float reads them
    q: np.ndarray           # (T, 12) rad
    contacts: np.ndarray    # (T, 4)
    acc: np.ndarray         # (T, 3)
    phases: list            # PhaseSample per frame (stamp as received)


def make_segment(offset: float, gait_id: str, seconds: float = WALK_SECONDS) -> Segment:
    tr = _trial(seconds)
    stamps = [float_to_stamp(offset + float(x)) for x in tr.stamps]
    t = [stamp_to_float(s) for s in stamps]
    phases = [dataclasses.replace(p, stamp=tk, gait_id=gait_id) for p, tk in zip(tr.phases, t)]
    return Segment(stamps, t, np.asarray(tr.joint_positions, dtype=float),
                   np.asarray(tr.paw_contacts, dtype=bool), np.asarray(tr.acceleration),
                   phases)


def assessor_config():
    """The fuzz graph's assessor settings (its parameters below) as the core's config."""
    d = FitnessConfig()
    return FitnessConfig(transition=TRANSITION, assess=ASSESS, sensor_timeout=3600.0,
                         fitness_odometry=fitness_odometry_for('ers7'),
                         fall_tilt=math.radians(round(math.degrees(d.fall_tilt), 9)))


@dataclass
class Expected:
    """The core's outputs on the valid walk, and how many of each exist after frame k."""

    steps: list             # StepResult
    reports: list           # FitnessResult
    steps_by_frame: list[int]
    reports_by_frame: list[int]
    t: list[float]          # the frames' stamps, s


def expected_outputs(segments: Sequence[Segment], *, pause_between: bool) -> Expected:
    """The odometry estimator and the assessor of the core, frame by frame (the batch inputs
    give the same, docs/design.md), on ``segments`` one after the other; ``pause_between``:
    a press and a release at the last stamp of each segment before the next."""
    kin = LegKinematics(load_robot('ers7'))
    feet, forearms = HindFeet(kin.forward), Forearms(kin)
    est = OdometryEstimator(None, forearms)
    fa = FitnessAssessor(assessor_config())
    steps, reports, by_s, by_r = [], [], [], []
    pending: list = []
    for j, seg in enumerate(segments):
        if j and pause_between:
            last = segments[j - 1].t[-1]
            reports += fa.pause(True, stamp=last)
            reports += fa.pause(False, stamp=last)
        for i, t in enumerate(seg.t):
            q = seg.q[i]
            ups = est.add_positions(t, *feet.positions(q), forearms.angles(q))
            ups += est.add_contacts(t, bool(seg.contacts[i, 2]), bool(seg.contacts[i, 3]))
            ups += est.add_phase(seg.phases[i])
            new = [u.step for u in ups]
            steps += new
            pending += new
            reports += fa.on_phase(seg.phases[i])
            reports += fa.on_imu(t, seg.acc[i])
            pending.sort(key=lambda s: s.end)
            while pending and pending[0].end <= t:
                reports += fa.on_step(pending.pop(0))
            by_s.append(len(steps))
            by_r.append(len(reports))
    return Expected(steps, reports, by_s, by_r, [t for seg in segments for t in seg.t])


def same_step(msg, want) -> str | None:
    """None if the StepOdometry ``msg`` is the core's ``want``, field for field, else what
    differs."""
    got = msg_to_step_result(msg)
    for f in ('gait_id', 'step_index', 'valid', 'reason'):
        if getattr(got, f) != getattr(want, f):
            return f'step {want.step_index}: {f} {getattr(got, f)!r}, the core {getattr(want, f)!r}'
    if abs(got.end - want.end) > 1e-9:
        return f'step {want.step_index}: ends at {got.end}, the core at {want.end}'
    for f in ('measured', 'measured_swing', 'measured_exact', 'measured_forearm',
              'measured_rigid', 'requested', 'executed', 'contact_fraction'):
        a, b = np.asarray(getattr(got, f)), np.asarray(getattr(want, f))
        if a.shape != b.shape or not np.array_equal(a, b, equal_nan=True):
            return f'step {want.step_index}: {f} {a.tolist()}, the core {b.tolist()}'
    return None


def same_report(msg, want) -> str | None:
    got = (msg.gait_id, msg.status, msg.valid, msg.steps_assessed, msg.fitness, msg.error,
           msg.vibration)
    ref = (want.gait_id, want.status, want.valid, want.steps_assessed, want.fitness, want.error,
           want.vibration)
    if got != ref or abs(stamp_to_float(msg.header.stamp) - want.stamp) > 1e-9:
        return f'report {got} at {stamp_to_float(msg.header.stamp)}, the core {ref} at {want.stamp}'
    return None


# --------------------------------------------------------------------------------------------
# Messages of the walk
# --------------------------------------------------------------------------------------------

BATCH = 4


def sensor_batch(seg: Segment, idx: Sequence[int]):
    m = SensorBatch()
    m.stamps = [seg.stamps[i] for i in idx]
    m.header.stamp = m.stamps[-1]
    m.header.frame_id = 'base_link'
    m.joint_names = list(JOINT_NAMES)
    m.positions = [float(v) for i in idx for v in seg.q[i]]
    m.paw_names = list(LEGS)
    m.paw_contacts = [bool(c) for i in idx for c in seg.contacts[i]]
    m.accelerations = [float(v) for i in idx for v in seg.acc[i]]
    m.back_switch = [False] * len(idx)
    return m


def phase_batch(seg: Segment, idx: Sequence[int]):
    m = StepPhaseBatch()
    m.stamps = [seg.stamps[i] for i in idx]
    m.header.stamp = m.stamps[0]
    ph = [seg.phases[i] for i in idx]
    m.gait_ids = [p.gait_id for p in ph]
    m.step_index = [int(p.step_index) & 0xFFFFFFFF for p in ph]
    m.phase = [float(p.phase) for p in ph]
    m.step_start = [bool(p.step_start) for p in ph]
    m.requested = [float(v) for p in ph for v in p.requested]
    m.executed = [float(v) for p in ph for v in p.executed]
    return m


def joint_state(seg: Segment, i: int):
    m = JointState(name=list(JOINT_NAMES), position=[float(v) for v in seg.q[i]])
    m.header.stamp = seg.stamps[i]
    return m


def foot_contacts(seg: Segment, i: int):
    m = FootContacts(names=list(LEGS), contact=[bool(c) for c in seg.contacts[i]])
    m.header.stamp = seg.stamps[i]
    return m


def step_phase(seg: Segment, i: int):
    return step_phase_msg(seg.phases[i], stamp=seg.stamps[i])


def imu(seg: Segment, i: int):
    m = Imu()
    m.header.stamp = seg.stamps[i]
    m.header.frame_id = 'base_link'
    a = seg.acc[i]
    m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = (
        float(a[0]), float(a[1]), float(a[2]))
    m.orientation_covariance[0] = -1.0
    m.angular_velocity_covariance[0] = -1.0
    return m


# --------------------------------------------------------------------------------------------
# What each raw-reading node does with an input (its reader, then its conversion)
# --------------------------------------------------------------------------------------------

def _reader(msg_type, fields):
    return CdrReader(msg_type, fields)


@lru_cache(maxsize=None)
def _readers() -> dict[str, Any]:

    return {
        'odometry sensor_batch': _reader(SensorBatch, ('stamps', 'joint_names', 'positions',
                                                       'paw_names', 'paw_contacts')),
        'assessor sensor_batch': _reader(SensorBatch, ('stamps', 'accelerations')),
        'engine sensor_batch': _reader(SensorBatch, BATCH_STAMP_FIELDS),
        'step_phase_batch': _reader(StepPhaseBatch, STEP_PHASE_BATCH_FIELDS),
        'joint_states': _reader(JointState, JOINT_STATE_FIELDS),
        'foot_contacts': _reader(FootContacts, FOOT_CONTACTS_FIELDS),
        'step_phase': _reader(StepPhase, STEP_PHASE_FIELDS),
        'imu': _reader(Imu, IMU_FIELDS),
        'joint_commands': _reader(JointState, JOINT_STATE_FIELDS),
        'joint_command_batch': _reader(JointTrajectory, ('header.stamp', 'joint_names',
                                                         'points')),
    }


def _hind_front():
    hind = [n for n in JOINT_NAMES if n[:2] in ('lh', 'rh')]
    front = [n for n in JOINT_NAMES if n[:2] in ('lf', 'rf')]
    return hind, front


def within_horizon(stamp: float, clock: float, what: str, extra: float = 0.0) -> None:
    """The nodes' time sanity (nodes.common.StampHorizon): InputMessageError for a stamp (s)
    more than STAMP_HORIZON (+ ``extra``) ahead of the node clock ``clock`` (s)."""
    if stamp > clock + STAMP_HORIZON + extra:
        raise InputMessageError(f'rejected {what} stamped {stamp:.3f} s: more than '
                                f'{STAMP_HORIZON + extra:g} s ahead of the node clock')


def _read(name: str, data: bytes):
    return _readers()[name].read(on_the_wire(data))


# What each node does with an input read raw (its reader, its conversion, its time sanity
# against the node clock ``clock``): the refusal, or None (taken)

def verdict_odometry_batch(data: bytes, clock: float) -> str | None:
    """The odometry estimator takes a sensor_batch with one frame of finite hind angles."""
    hind, _ = _hind_front()

    def run():
        v = _read('odometry sensor_batch', data)
        stamps = sensor_batch_stamps(v)
        sensor_batch_contacts(v, ('lh', 'rh'))
        q = sensor_batch_angles(v, hind)
        within_horizon(max(stamps), clock, 'sensor_batch')
        if not np.isfinite(q).all(axis=1).any():
            raise InputMessageError('sensor_batch: a hind joint angle is not finite')
    return _why(run)


def verdict_assessor_batch(data: bytes, clock: float) -> str | None:
    """The assessor takes a sensor_batch with one frame of finite accelerations."""
    def run():
        v = _read('assessor sensor_batch', data)
        stamps = sensor_batch_stamps(v)
        a = sensor_batch_accelerations(v)
        within_horizon(max(stamps), clock, 'sensor_batch')
        if not np.isfinite(a).all(axis=1).any():
            raise InputMessageError('sensor_batch: acceleration is not finite')
    return _why(run)


def verdict_engine_batch(data: bytes, clock: float) -> str | None:
    def run():
        stamps = batch_stamps_ns(_read('engine sensor_batch', data))
        check_batch_stamps(stamps, 'sensor_batch')
        within_horizon(stamps[-1] * 1e-9, clock, 'sensor_batch')
    return _why(run)


def verdict_phase_batch(data: bytes, clock: float) -> str | None:
    def run():
        samples = step_phase_batch_to_samples(_read('step_phase_batch', data))
        within_horizon(max(x.stamp for x in samples), clock, 'step_phase_batch')
    return _why(run)


def verdict_joint_states(data: bytes, clock: float) -> str | None:
    hind, _ = _hind_front()

    def run():
        v = _read('joint_states', data)
        within_horizon(stamp_to_float(v.header.stamp), clock, 'joint_states')
        joint_state_to_angles(v, hind)
    return _why(run)


def verdict_foot_contacts(data: bytes, clock: float) -> str | None:
    def run():
        v = _read('foot_contacts', data)
        within_horizon(stamp_to_float(v.header.stamp), clock, 'foot_contacts')
        foot_contacts_to_bools(v, ('lh', 'rh'))
    return _why(run)


def verdict_step_phase(data: bytes, clock: float) -> str | None:
    def run():
        within_horizon(step_phase_to_sample(_read('step_phase', data)).stamp, clock,
                       'step_phase')
    return _why(run)


def verdict_imu(data: bytes, clock: float) -> str | None:
    def run():
        within_horizon(imu_to_acceleration(_read('imu', data))[0], clock, 'imu')
    return _why(run)


def _serialized(msg_or_bytes) -> bytes:
    return msg_or_bytes if isinstance(msg_or_bytes, bytes) else serialize_message(msg_or_bytes)


# --------------------------------------------------------------------------------------------
# The campaign: the groups' nodes in one domain, the groups one after the other
# --------------------------------------------------------------------------------------------

class Group:
    """One namespace of node processes and the surfaces it serves."""

    ns = ''
    surfaces: tuple[str, ...] = ()
    #: exception types the InputGuard may name in this group's logs
    allowed_errors: tuple[str, ...] = ()

    def specs(self, workdir: Path) -> list[NodeSpec]:
        raise NotImplementedError

    def run(self, camp: 'Campaign', inputs: Inputs) -> None:
        raise NotImplementedError

    def topic(self, name: str) -> str:
        return f'/{self.ns}/{name}'

    def on_sim_time(self, executable: str, parameters: dict[str, Any]) -> NodeSpec:
        """A node of this group on the group's sim time, as the learn graph runs the robot's
        nodes (``use_sim_time``, ``/clock`` remapped into the namespace): its time sanity
        judges stamps against the clock the fuzzer publishes with the valid traffic."""
        return NodeSpec(executable, self.ns, {**parameters, 'use_sim_time': True,
                                              'stamp_horizon': STAMP_HORIZON},
                        remappings=(('/clock', self.topic('clock')),))


class Campaign:
    """The node processes of the groups needed, the fuzzer's driver, the counts."""

    def __init__(self, rng: random.Random, n: int, workdir: Path, surfaces: Sequence[str],
                 domain_id: int, exclude: Sequence[str] = ()) -> None:
        self.rng, self.n, self.workdir = rng, n, Path(workdir)
        self.surfaces = tuple(surfaces)
        self.exclude = tuple(exclude)
        self.counts = {s: FuzzCount(s) for s in self.surfaces}
        self.groups = [g() for g in GROUPS if set(g.surfaces) & set(self.surfaces)]
        self.workdir.mkdir(parents=True, exist_ok=True)
        env = node_env(domain_id)
        self.procs: dict[str, NodeProc] = {}
        for g in self.groups:
            for spec in g.specs(self.workdir):
                self.procs[spec.label] = NodeProc(spec, self.workdir, env)
        self.driver = Driver(domain_id)
        #: s each group took (its nodes started with all the others before)
        self.seconds: dict[str, float] = {}

    def excluded(self, what: str) -> bool:
        """Whether an input described by ``what`` is of an excluded kind (a word of it)."""
        return any(x in what for x in self.exclude)

    def proc(self, group: Group, executable: str) -> NodeProc:
        return self.procs[f'{group.ns}/{executable}']

    def warm(self, group: Group) -> None:
        """The group's nodes have warmed up: their memory from here on is bounded."""
        for label, p in self.procs.items():
            if label.startswith(group.ns + '/'):
                p.rss_warm = p.rss_kib()

    def alive(self, group: Group, inputs: Inputs) -> None:
        for label, p in self.procs.items():
            if label.startswith(group.ns + '/') and not p.alive():
                inputs.fail(group.surfaces, f'{label} died (exit {p.popen.returncode}): '
                                            f'{p.text()[-300:]!r}')

    def run(self) -> list[FuzzCount]:
        try:
            for g in self.groups:
                budget = {s: self.n for s in g.surfaces if s in self.surfaces}
                inputs = self.inputs = Inputs(self.counts, budget)
                t0 = time.monotonic()
                try:
                    g.run(self, inputs)
                    self.alive(g, inputs)
                    self._memory(g, inputs)
                except GroupFailed:
                    pass
                self.seconds[g.ns] = time.monotonic() - t0
        finally:
            self.driver.close()
            for p in self.procs.values():
                p.stop()
        for g in self.groups:
            after = getattr(g, 'after_stop', None)
            if after is not None:
                with contextlib.suppress(GroupFailed):
                    after(self, Inputs(self.counts, {}))
            for label, p in self.procs.items():
                if label.startswith(g.ns + '/'):
                    for problem in log_problems(p.text(), g.allowed_errors):
                        for s in g.surfaces:
                            if s in self.counts:
                                self.counts[s].fail(f'{label}: {problem}')
        return [self.counts[s] for s in self.surfaces]

    def _memory(self, g: Group, inputs: Inputs) -> None:
        for label, p in self.procs.items():
            if not label.startswith(g.ns + '/') or p.rss_warm is None:
                continue
            now = p.rss_kib()
            if now is not None and now - p.rss_warm > RSS_GROWTH_MIB * 1024:
                inputs.fail(g.surfaces, f'{label}: VmRSS grew by {(now - p.rss_warm) / 1024:.1f}'
                                        f' MiB (from {p.rss_warm / 1024:.1f} MiB) during the '
                                        f'inputs, more than {RSS_GROWTH_MIB:g} MiB')
            p.rss_final = now


def _wait_connected(camp: Campaign, group: Group, writers: dict, readers: dict | None = None,
                    timeout: float = 60.0) -> None:
    """Until each of the fuzzer's ``writers`` has matched that many readers, and each of its
    subscriptions to the topics in ``readers`` (name: writers) that many writers."""
    subs = {s.topic_name: s for s in camp.driver.node.subscriptions}
    readers = readers or {}

    def connected() -> bool:
        return (all(p.get_subscription_count() >= n for p, n in writers.items())
                and all(subs[group.topic(t)].get_publisher_count() >= n
                        for t, n in readers.items()))
    if not camp.driver.spin_until(connected, timeout):
        camp.alive(group, camp.inputs)
        camp.inputs.fail(group.surfaces, f'{group.ns}: the nodes never connected')


# --------------------------------------------------------------------------------------------
# fz_batch and fz_frames: the odometry estimator and the fitness assessor
# --------------------------------------------------------------------------------------------

def _assessor_params(**extra) -> dict[str, Any]:
    return {'transition': TRANSITION, 'assess': ASSESS, 'sensor_timeout': 3600.0,
            'edge_wait': 0.01, 'poll_period': 0.01, 'progress_period': 0.02, **extra}


def _bad_batch(rng: random.Random, valid, seg: Segment, idx, prev) -> tuple[str, Any]:
    """A malformed sensor_batch for the frames ``idx`` whose valid batch is ``valid``
    (published right after it): (what, message or bytes, stamped far ahead). A copy with the
    frames' own stamps is refused whole by the node that reads the broken field, and the other
    node reads the same values as in the valid batch (a duplicate: the valid one is then
    dropped as such). Raw corruptions are made of the previous batch ``prev``: whatever a
    reader takes of it is older than what it has."""
    m = copy.deepcopy(valid)
    k = rng.randrange(14)
    n = len(idx)
    if k == 0:
        m.positions = m.positions[:-1]
        return 'positions one short', m
    if k == 1:
        m.positions = [rng.choice([math.nan, math.inf, -math.inf]) for _ in m.positions]
        return 'every angle NaN or infinite', m
    if k == 2:
        hind, _ = _hind_front()
        m.joint_names = [f'joint{rng.randrange(10**6)}' if x in hind else x
                         for x in m.joint_names]
        return 'hind joints renamed to unknown names', m
    if k == 3:
        m.joint_names = [m.joint_names[-1]] + list(m.joint_names[1:])
        return 'a duplicate joint name', m
    if k == 4:
        m.paw_names = ['lf', 'rf', 'lh']
        return 'paw rh missing', m
    if k == 5:
        m.paw_contacts = m.paw_contacts[:-1]
        return 'paw contacts one short', m
    if k == 6:
        m.accelerations = m.accelerations[:-rng.randrange(1, 4)]
        return 'accelerations short', m
    if k == 7:
        m.accelerations = [rng.choice([math.nan, math.inf, -math.inf])
                           for _ in m.accelerations]
        return 'every acceleration NaN or infinite', m
    if k == 8 and n > 1:
        m.stamps = list(reversed(m.stamps))
        return 'stamps decreasing', m
    if k == 9:
        m.stamps, m.positions, m.paw_contacts, m.accelerations, m.back_switch = [], [], [], [], []
        return 'an empty batch', m
    if k == 10:
        what, stamp = _odd_stamp(rng, seg.t[idx[-1]])
        m.stamps = [copy.deepcopy(stamp) for _ in m.stamps]
        return f'{what} on every frame (so not increasing)', m
    if k == 11:
        what, m.stamps = _odd_stamps(rng, seg.t[idx[-1]], n)
        return f'{what} (frames 8 ms apart)', m
    what, data = raw_mutant(rng, prev)
    return f'raw: {what} (of the batch before)', data


def _bad_phase_batch(rng: random.Random, valid, seg: Segment, idx, prev) -> tuple[str, Any]:
    m = copy.deepcopy(valid)
    k = rng.randrange(10)
    if k == 0:
        m.phase = [rng.choice([1.5, -0.1, math.nan, 1e300]) for _ in m.phase]
        return 'phases outside [0, 1]', m
    if k == 1:
        m.executed = [rng.choice([math.nan, math.inf, 1e300, -20.0]) for _ in m.executed]
        return 'executed motion NaN, infinite or huge', m
    if k == 2:
        m.requested = [rng.choice([math.nan, -math.inf, 1e12]) for _ in m.requested]
        return 'requested motion NaN, infinite or huge', m
    if k == 3:
        m.gait_ids = m.gait_ids[:-1]
        return 'gait ids one short', m
    if k == 4:
        m.requested = m.requested[:-1]
        return 'requested one short', m
    if k == 5 and len(idx) > 1:
        m.stamps = list(reversed(m.stamps))
        return 'stamps decreasing', m
    if k == 6:
        m.stamps, m.gait_ids, m.step_index, m.phase, m.step_start = [], [], [], [], []
        m.requested, m.executed = [], []
        return 'an empty batch', m
    if k == 7:
        what, m.stamps = _odd_stamps(rng, seg.t[idx[-1]], len(idx))
        return f'{what} (frames 8 ms apart)', m
    what, data = raw_mutant(rng, prev)
    return f'raw: {what} (of the batch before)', data


def _forged_step(rng: random.Random, gait_id: str, now: float) -> tuple[str, Any]:
    """A StepOdometry the assessor must not count: another gait's, or the walked gait's with a
    step index the engine never gave, or with values no step has."""
    m = StepOdometry()
    m.header.stamp = float_to_stamp(now)
    m.gait_id = f'forged/{rng.randrange(10**9)}'
    m.step_index = rng.randrange(2**32)
    m.duration = rng.choice([0.5, math.nan, -1.0, math.inf, 1e300])
    m.valid = rng.random() < 0.5
    m.reason = rng.choice(['', 'frame_gap: forged', 'x' * rng.randrange(2000)])
    for f in ('measured', 'measured_swing', 'measured_exact', 'measured_forearm',
              'measured_rigid', 'requested', 'executed'):
        t = getattr(m, f)
        t.linear.x, t.linear.y, t.angular.z = (_odd_float(rng), rng.uniform(-1, 1),
                                               _odd_float(rng))
    m.contact_fraction = [rng.uniform(-1, 2) for _ in range(rng.randrange(4))]
    k = rng.randrange(5)
    if k == 0:
        m.gait_id = gait_id
        m.step_index = 2**32 - 1 - rng.randrange(1000)
        return 'the walked gait with a step index never walked', m
    if k == 1:
        what, stamp = _odd_stamp(rng, now)
        m.header.stamp = stamp
        return f'another gait, {what}', m
    if k == 2:
        what, data = raw_mutant(rng, m)
        return f'raw: {what} (of another gait\'s step)', data
    if k == 3:
        m.gait_id = ''
        return 'an empty gait id', m
    return 'another gait\'s step with impossible values', m


def _forged_edge(rng: random.Random, now: float) -> tuple[str, Any]:
    m = BackSwitchEdge(pressed=rng.random() < 0.5)
    k = rng.randrange(3)
    if k == 0:
        what, data = raw_mutant(rng, m)
        return f'raw: {what}', data
    what, stamp = _odd_stamp(rng, now)
    m.header.stamp = stamp
    return f'an edge with a {what}', m


#: frames a node's steps and reports may lag the frames it was sent (three batches)
LAG = 3 * 4


class _Walker:
    """Walks segments through fz_batch or fz_frames, checking the outputs against the core."""

    def __init__(self, camp: Campaign, group: Group, inputs: Inputs, expected: Expected,
                 gaits: Iterable[str]):
        self.camp, self.group, self.inputs, self.exp = camp, group, inputs, expected
        d = camp.driver
        walked = set(gaits)
        self.steps: list = []
        # the odometry's steps: the fuzzer hears its own forged ones on the topic too, told
        # apart by their gait ids and step indices (never the walk's)
        d.node.create_subscription(
            StepOdometry, group.topic('step_odometry'),
            lambda m: self.steps.append(m) if m.gait_id in walked and m.step_index < 2**31
            else None, _deep_qos())
        self.reports = d.subscribe(FitnessReport, group.topic('fitness'))
        self.odom = d.subscribe(Odometry, group.topic('odom'))
        self.frames_done = 0          # frames of all segments walked so far

    def stamps_seen(self) -> set:
        return {(m.header.stamp.sec, m.header.stamp.nanosec) for m in self.odom}

    def check(self, final: bool = False) -> None:
        """The steps and reports so far are the core's: at most those the core has after the
        frames walked, at least those it had LAG frames before (the node reads its topics in
        its own order); all of them if ``final``."""
        exp, k = self.exp, self.frames_done - 1
        n_steps = exp.steps_by_frame[k] if k >= 0 else 0
        n_reports = exp.reports_by_frame[k] if k >= 0 else 0
        j = k if final else k - LAG
        need_s = exp.steps_by_frame[j] if j >= 0 else 0
        need_r = exp.reports_by_frame[j] if j >= 0 else 0
        d = self.camp.driver
        ok = d.spin_until(lambda: len(self.steps) >= need_s and len(self.reports) >= need_r,
                          4 * ANSWER_TIMEOUT if final else ANSWER_TIMEOUT)
        if not ok:
            self.camp.alive(self.group, self.inputs)
            self.inputs.fail(self.group.surfaces,
                             f'{self.group.ns}: {len(self.steps)} of {need_s} steps and '
                             f'{len(self.reports)} of {need_r} reports came by '
                             f'{exp.t[max(j, 0)]:.3f} s')
        if final:
            d.spin_for(0.1)
        if len(self.steps) > n_steps or len(self.reports) > n_reports:
            self.inputs.fail(self.group.surfaces,
                             f'{self.group.ns}: {len(self.steps)} steps and {len(self.reports)}'
                             f' reports where the core has {n_steps} and {n_reports}')
        for msg, want in zip(self.steps, exp.steps):
            diff = same_step(msg, want)
            if diff:
                self.inputs.fail(self.group.surfaces, f'{self.group.ns}/odometry_estimator: {diff}')
        for msg, want in zip(self.reports, exp.reports):
            diff = same_report(msg, want)
            if diff:
                self.inputs.fail(self.group.surfaces, f'{self.group.ns}/fitness_assessor: {diff}')
        self.inputs.passed()


class BatchGroup(Group):
    """fz_batch: the odometry estimator and the assessor on sensor_batch and step_phase_batch
    (the odometry's step_odometry feeds the assessor); the assessor's pause service."""

    ns = 'fz_batch'
    surfaces = ('sensor_batch', 'step_phase_batch', 'step_odometry', 'back_switch/edge',
                'fitness_assessor/pause')

    def specs(self, workdir: Path) -> list[NodeSpec]:
        return [self.on_sim_time('odometry_estimator', {}),
                self.on_sim_time('fitness_assessor', _assessor_params())]

    def run(self, camp: Campaign, inputs: Inputs) -> None:
        d = camp.driver
        a = make_segment(WALK_START, 'ers7_initial')
        b = make_segment(2 * WALK_START, 'fuzz/after-pause')
        pause = 'fitness_assessor/pause' in camp.surfaces
        exp = expected_outputs([a, b] if pause else [a], pause_between=True)
        sb = d.publisher(SensorBatch, self.topic('sensor_batch'))
        pb = d.publisher(StepPhaseBatch, self.topic('step_phase_batch'))
        so = d.publisher(StepOdometry, self.topic('step_odometry'))
        ed = d.publisher(BackSwitchEdge, self.topic('back_switch/edge'))
        ck = d.publisher(Clock, self.topic('clock'))
        w = _Walker(camp, self, inputs, exp, ('ers7_initial', 'fuzz/after-pause'))
        # sensor_batch, step_phase_batch and clock: both nodes; step_odometry: the assessor
        # and the fuzzer itself
        _wait_connected(camp, self, {sb: 2, pb: 2, so: 2, ed: 1, ck: 2},
                        {'step_odometry': 2, 'fitness': 1, 'odom': 1})
        n_batches = math.ceil(len(a.t) / BATCH)
        per = {s: math.ceil(inputs.wanted(s) / max(1, n_batches - 2))
               for s in ('sensor_batch', 'step_phase_batch', 'step_odometry',
                         'back_switch/edge')}
        per['sensor_batch'] = math.ceil(per['sensor_batch'] / 2)   # two readers
        per['step_phase_batch'] = math.ceil(per['step_phase_batch'] / 2)
        prev_sb = prev_pb = None
        for k in range(n_batches):
            idx = list(range(k * BATCH, min((k + 1) * BATCH, len(a.t))))
            vs, vp = sensor_batch(a, idx), phase_batch(a, idx)
            ck.publish(Clock(clock=a.stamps[idx[-1]]))    # the robot's time, as the bridge's
            if k > 0:      # the first batch is the warm-up
                self._inputs(camp, inputs, a, idx, vs, vp, prev_sb, prev_pb, per,
                             sb, pb, so, ed)
            sb.publish(vs)
            pb.publish(vp)
            prev_sb, prev_pb = vs, vp
            last = (a.stamps[idx[-1]].sec, a.stamps[idx[-1]].nanosec)
            w.frames_done = idx[-1] + 1
            if k == 0:        # the first batch again until it is read (a duplicate changes
                for _ in range(20):                   # nothing): the links are up
                    if d.spin_until(lambda: last in w.stamps_seen(), 0.5):
                        break
                    ck.publish(Clock(clock=a.stamps[idx[-1]]))
                    sb.publish(vs)
                    pb.publish(vp)
                camp.warm(self)
            if not d.spin_until(lambda: last in w.stamps_seen()):
                camp.alive(self, inputs)
                inputs.fail(self.surfaces, f'{self.ns}/odometry_estimator: no odom for the '
                                           f'batch ending at {a.t[idx[-1]]:.3f} s')
            w.check()
        w.check(final=True)
        if pause:
            self._pause_storm(camp, inputs, a, ed)
            for k in range(math.ceil(len(b.t) / BATCH)):
                idx = list(range(k * BATCH, min((k + 1) * BATCH, len(b.t))))
                ck.publish(Clock(clock=b.stamps[idx[-1]]))
                sb.publish(sensor_batch(b, idx))
                pb.publish(phase_batch(b, idx))
                w.frames_done = len(a.t) + idx[-1] + 1
                last = (b.stamps[idx[-1]].sec, b.stamps[idx[-1]].nanosec)
                if not d.spin_until(lambda: last in w.stamps_seen()):
                    camp.alive(self, inputs)
                    inputs.fail(self.surfaces, f'{self.ns}: no odom after the pause calls')
            w.check(final=True)

    def _inputs(self, camp, inputs, seg, idx, vs, vp, prev_sb, prev_pb, per, sb, pb, so, ed):
        rng = camp.rng
        now = seg.t[idx[-1]]
        for _ in range(per['sensor_batch']):
            if inputs.wanted('sensor_batch') <= 0:
                break
            what, m = _bad_batch(rng, vs, seg, idx, prev_sb)
            if camp.excluded(what):
                continue
            data = _serialized(m)
            inputs.record('sensor_batch', f'odometry: {what}', verdict_odometry_batch(data, now))
            inputs.record('sensor_batch', f'assessor: {what}', verdict_assessor_batch(data, now))
            sb.publish(data)
        for _ in range(per['step_phase_batch']):
            if inputs.wanted('step_phase_batch') <= 0:
                break
            what, m = _bad_phase_batch(rng, vp, seg, idx, prev_pb)
            if camp.excluded(what):
                continue
            data = _serialized(m)
            reason = verdict_phase_batch(data, now)
            inputs.record('step_phase_batch', f'odometry: {what}', reason)
            inputs.record('step_phase_batch', f'assessor: {what}', reason)
            pb.publish(data)
        for _ in range(per['step_odometry']):
            if inputs.wanted('step_odometry') <= 0:
                break
            what, m = _forged_step(rng, seg.phases[idx[-1]].gait_id, now)
            if camp.excluded(what):
                continue
            reason, msg = typed(StepOdometry, m)
            if msg is not None:
                reason = _why(lambda: within_horizon(msg_to_step_result(msg).end, now,
                                                     'step_odometry'))
            inputs.record('step_odometry', what, reason)
            so.publish(m)
        for _ in range(per['back_switch/edge']):
            if inputs.wanted('back_switch/edge') <= 0:
                break
            what, m = _forged_edge(rng, now)
            if camp.excluded(what):
                continue
            reason, msg = typed(BackSwitchEdge, m)
            if msg is not None:
                reason = _why(lambda: within_horizon(stamp_to_float(msg.header.stamp), now,
                                                     'back_switch/edge'))
            inputs.record('back_switch/edge', what, reason)
            ed.publish(m)

    def _pause_storm(self, camp: Campaign, inputs: Inputs, seg: Segment, ed) -> None:
        """n calls of ~/pause, in and out of order, with and without their edges, some edges
        stamped far away, some calls not waited for; then pairs of clean press and release at
        the walk's last stamp until the edges left over are used up. Every call must be
        answered with one line, at a stamp no further than the horizon ahead of the walk's
        last; the walk after it must be assessed as the core assesses it after one clean press
        and release."""
        d, rng = camp.driver, camp.rng
        client = d.node.create_client(SetBool, self.topic('fitness_assessor/pause'))
        if not d.spin_until(client.service_is_ready, 20.0):
            inputs.fail(self.surfaces, f'{self.ns}: fitness_assessor/pause never came up')
        last = seg.t[-1]
        unwaited: list = []

        def answered(value: bool, what: str, fut) -> str:
            res = fut.result()
            text = res.message
            if not res.success or not clear_message(text):
                inputs.fail(['fitness_assessor/pause'], f'pause({value}) after {what}: answered '
                                                        f'{res.success} {text!r}')
            m = re.search(r' at (-?[0-9.]+(?:e[+-]?[0-9]+)?) s', text)
            if m and float(m.group(1)) > last + STAMP_HORIZON:
                inputs.fail(['fitness_assessor/pause', 'back_switch/edge'],
                            f'pause({value}) after {what} took effect at {m.group(1)} s, more '
                            f'than {STAMP_HORIZON:g} s past the robot\'s time {last:.3f} s (a '
                            f'forged edge\'s stamp)')
            return text

        def call(value: bool, what: str) -> str:
            fut = client.call_async(SetBool.Request(data=value))
            if not d.spin_until(fut.done, ANSWER_TIMEOUT):
                camp.alive(self, inputs)
                inputs.fail(['fitness_assessor/pause'], f'pause({value}) after {what}: no answer')
            return answered(value, what, fut)

        def edge(value: bool, stamp) -> None:
            ed.publish(BackSwitchEdge(header=Header(stamp=stamp), pressed=value))

        while inputs.wanted('fitness_assessor/pause') > 0:
            value = rng.random() < 0.5
            k = rng.randrange(10)
            if k < 4:
                what = 'its edge'
                edge(value, float_to_stamp(rng.uniform(seg.t[0], last)))
            elif k < 6:
                what = 'an edge of the other direction'
                edge(not value, float_to_stamp(rng.uniform(seg.t[0], last)))
            elif k < 8:
                desc, stamp = _odd_stamp(rng, last)
                if camp.excluded(desc):
                    continue
                what = f'an edge with a {desc}'
                edge(value, stamp)
                inputs.record('back_switch/edge', f'{what} (then its call)', _why(
                    lambda: within_horizon(stamp_to_float(stamp), last, 'back_switch/edge')))
            elif k < 9:
                what = 'no edge'
            else:
                what = 'a call right before'
                unwaited.append((not value, client.call_async(SetBool.Request(data=not value))))
                inputs.record('fitness_assessor/pause', 'a call not waited for', None)
            call(value, what)
            inputs.record('fitness_assessor/pause', f'pause({value}) after {what}', None)
        for _ in range(17):          # PauseMatcher keeps at most 16 unclaimed edges
            edge(True, seg.stamps[-1])
            call(True, 'the clean press')
            edge(False, seg.stamps[-1])
            text = call(False, 'the clean release')
        if f'at {last:.3f} s' not in text:
            inputs.fail(['fitness_assessor/pause'], f'the clean release was not at the walk\'s '
                                                    f'last stamp: {text!r}')
        for value, fut in unwaited:
            if not d.spin_until(fut.done, ANSWER_TIMEOUT):
                inputs.fail(['fitness_assessor/pause'], f'pause({value}) not waited for: never '
                                                        f'answered')
            answered(value, 'a call not waited for', fut)
        inputs.passed()


def _bad_frame(rng: random.Random, topic: str, valid, seg: Segment, i: int,
               prev) -> tuple[str, Any]:
    """A malformed per-frame message of ``topic`` for frame ``i`` (published right before
    the valid one ``valid``): refused whole, with the frame's own stamp; or a raw corruption
    of the frame before (``prev``)."""
    m = copy.deepcopy(valid)
    k = rng.randrange(6)
    hind, _ = _hind_front()
    if k == 5 or prev is None:
        what, data = raw_mutant(rng, prev if prev is not None else valid)
        return f'raw: {what} (of the frame before)', data
    if k == 4:
        what, stamp = _odd_stamp(rng, seg.t[i])
        m.header.stamp = stamp
        if topic == 'joint_states':
            m.position = [math.nan] * len(m.position)
        elif topic == 'foot_contacts':
            m.names = m.names[:2]
        elif topic == 'step_phase':
            m.phase = math.nan
        else:
            m.linear_acceleration.z = math.nan
        return f'a refused message with a {what}', m
    if topic == 'joint_states':
        j = m.name.index(rng.choice(hind))
        if k == 0:
            m.position = list(m.position)[:-1]
            return 'one position fewer than names', m
        if k == 1:
            m.position = list(m.position)
            m.position[j] = rng.choice([math.nan, math.inf, -math.inf])
            return f'{m.name[j]} not finite', m
        if k == 2:
            m.name = list(m.name)
            m.name[j] = 'x' * rng.randrange(1, 300)
            return f'{valid.name[j]} renamed to an unknown joint', m
        m.name = list(m.name)
        m.name[j] = m.name[(j + 1) % len(m.name)]
        return 'a joint named twice', m
    if topic == 'foot_contacts':
        if k == 0:
            m.contact = list(m.contact)[:-1]
            return 'one contact fewer than names', m
        if k == 1:
            m.names = ['lf', 'rf', 'lh']
            m.contact = list(m.contact)[:3]
            return 'paw rh missing', m
        if k == 2:
            m.names = [f'paw{rng.randrange(1000)}' for _ in m.names]
            return 'unknown paw names', m
        m.names, m.contact = [], []
        return 'no paws', m
    if topic == 'step_phase':
        if k == 0:
            m.phase = rng.choice([1.0 + 1e-9, -1e-9, 2.0, math.nan, math.inf])
            return f'phase {m.phase}', m
        if k == 1:
            m.executed.linear.x = rng.choice([math.nan, math.inf, 1e300, 10.5])
            return f'executed x {m.executed.linear.x}', m
        if k == 2:
            m.requested.angular.z = rng.choice([math.nan, -math.inf, -1e6])
            return f'requested theta {m.requested.angular.z}', m
        m.executed.angular.z, m.phase = math.nan, -1.0
        return 'everything wrong', m
    if k == 0:
        m.linear_acceleration.x = math.nan
        return 'acceleration x NaN', m
    if k == 1:
        m.linear_acceleration.y = rng.choice([math.inf, -math.inf])
        return 'acceleration y infinite', m
    m.linear_acceleration.z = rng.choice([math.nan, math.inf])
    return 'acceleration z not finite', m


#: per-frame topic -> (reader node in fz_frames, the verdict of each node reading it)
_FRAME_READERS = {
    'joint_states': (('odometry', verdict_joint_states),),
    'foot_contacts': (('odometry', verdict_foot_contacts),),
    'step_phase': (('odometry', verdict_step_phase), ('assessor', verdict_step_phase)),
    'imu': (('assessor', verdict_imu),),
}


class FramesGroup(Group):
    """fz_frames: the odometry estimator and the assessor on the per-frame topics."""

    ns = 'fz_frames'
    surfaces = ('joint_states', 'foot_contacts', 'step_phase', 'imu')

    def specs(self, workdir: Path) -> list[NodeSpec]:
        ev = {'executor': 'events', 'input': 'frames'}
        return [self.on_sim_time('odometry_estimator', ev),
                self.on_sim_time('fitness_assessor', _assessor_params(**ev))]

    def run(self, camp: Campaign, inputs: Inputs) -> None:
        d, rng = camp.driver, camp.rng
        a = make_segment(WALK_START, 'ers7_initial')
        exp = expected_outputs([a], pause_between=False)
        makers = {'joint_states': joint_state, 'foot_contacts': foot_contacts,
                  'step_phase': step_phase, 'imu': imu}
        types = {'joint_states': JointState, 'foot_contacts': FootContacts,
                 'step_phase': StepPhase, 'imu': Imu}
        pubs = {t: d.publisher(types[t], self.topic(t)) for t in makers}
        ck = d.publisher(Clock, self.topic('clock'))
        w = _Walker(camp, self, inputs, exp, ('ers7_initial',))
        _wait_connected(camp, self, {ck: 2, **{p: len(_FRAME_READERS[t])
                                               for t, p in pubs.items()}},
                        {'step_odometry': 1, 'fitness': 1, 'odom': 1})
        frames = len(a.t)
        per = {t: inputs.wanted(t) / len(_FRAME_READERS[t]) / (frames - 8) for t in makers}
        owed = dict.fromkeys(makers, 0.0)
        prev: dict[str, Any] = dict.fromkeys(makers)
        for i in range(frames):
            valid = {t: makers[t](a, i) for t in makers}
            ck.publish(Clock(clock=a.stamps[i]))
            if i >= 4:
                for t in makers:
                    owed[t] += per[t]
                    while owed[t] >= 1 and inputs.wanted(t) > 0:
                        owed[t] -= 1
                        what, m = _bad_frame(rng, t, valid[t], a, i, prev[t])
                        if camp.excluded(what):
                            continue
                        data = _serialized(m)
                        for node, verdict in _FRAME_READERS[t]:
                            inputs.record(t, f'{node}: {what}', verdict(data, a.t[i]))
                        pubs[t].publish(data)
            for t in makers:
                pubs[t].publish(valid[t])
            prev = valid
            w.frames_done = i + 1
            if i == 0:        # the first frame again until it is read: the links are up
                first = (a.stamps[0].sec, a.stamps[0].nanosec)
                for _ in range(20):
                    if d.spin_until(lambda: first in w.stamps_seen(), 0.5):
                        break
                    ck.publish(Clock(clock=a.stamps[0]))
                    for t in makers:
                        pubs[t].publish(valid[t])
            if i % 4 == 3 or i == frames - 1:
                last = (a.stamps[i].sec, a.stamps[i].nanosec)
                if not d.spin_until(lambda: last in w.stamps_seen()):
                    camp.alive(self, inputs)
                    inputs.fail(self.surfaces, f'{self.ns}/odometry_estimator: no odom for the '
                                               f'frame at {a.t[i]:.3f} s')
                if i == 3:
                    camp.warm(self)
                w.check()
        w.check(final=True)


# --------------------------------------------------------------------------------------------
# fz_engine: the walking engine
# --------------------------------------------------------------------------------------------

FRAME_NS = 8_000_000
SECOND_NS = 1_000_000_000


def _ns_stamp(ns: int):
    return Time(sec=ns // SECOND_NS, nanosec=ns % SECOND_NS)


def _stamps_batch(last_ns: int, n: int = BATCH):
    """A sensor batch of ``n`` frames ending at ``last_ns`` (the engine reads its stamps)."""
    m = SensorBatch()
    m.stamps = [_ns_stamp(last_ns - (n - 1 - j) * FRAME_NS) for j in range(n)]
    m.header.stamp = m.stamps[-1]
    return m


def _bad_engine_batch(rng: random.Random, last_ns: int, prev) -> tuple[str, Any]:
    m = _stamps_batch(last_ns)
    k = rng.randrange(6)
    if k == 0:
        m.stamps = []
        return 'an empty batch', m
    if k == 1:
        m.stamps = list(reversed(m.stamps))
        return 'stamps decreasing', m
    if k == 2:
        m.stamps = [m.stamps[0]] * len(m.stamps)
        return 'stamps repeated', m
    if k == 3:
        what, m.stamps = _odd_stamps(rng, last_ns * 1e-9, BATCH)
        return f'{what} (frames 8 ms apart)', m
    if k == 4:
        return 'a batch answered long ago again', _stamps_batch(last_ns - 40 * FRAME_NS)
    what, data = raw_mutant(rng, prev)
    return f'raw: {what} (of the batch before)', data


def _bad_cmd_vel(rng: random.Random) -> tuple[str, Any]:
    m = Twist()
    m.linear.x = 0.1
    part, comp = rng.choice([('linear', 'x'), ('linear', 'y'), ('angular', 'z')])
    v = rng.choice([math.nan, math.inf, -math.inf, 1e6, -1e300])
    setattr(getattr(m, part), comp, v)
    what = f'{part}.{comp} {v}'
    if rng.random() < 0.3:
        kind, data = raw_mutant(rng, m, fixed_size=True)
        return f'raw: {kind} (of a twist with {what})', data
    return what, m


def cmd_vel_refusal(m) -> str | None:
    """The walking engine's answer to a cmd_vel: it ignores a request with a component that
    is not finite or of 1e6 and more (m/s, rad/s), and walks with any other."""
    v = twist_to_array(m)
    if not all(x == x and abs(x) < 1e6 for x in v):
        return f'ignored cmd_vel with non-finite values {v.tolist()}'
    return None


def _twist3(m) -> tuple[float, float, float]:
    return (float(m.linear.x), float(m.linear.y), float(m.angular.z))


def _forged_report(rng: random.Random, now: float, in_flight: Iterable[str]) -> tuple[str, Any]:
    """A FitnessReport of no gait in flight, with any values."""
    m = FitnessReport()
    m.header.stamp = float_to_stamp(now)
    m.gait_id = rng.choice([f'forged/g{rng.randrange(100)}/i{rng.randrange(100)}/a0', '',
                            'x' * rng.randrange(1, 5000), '\u00e9\u6f22\u5b57/\U0001F600'])
    while m.gait_id in set(in_flight):
        m.gait_id += '?'
    m.fitness = rng.choice([1.0, math.nan, math.inf, -1e300, 5e-324, 1e300])
    m.error, m.vibration, m.assessed_seconds = (_odd_float(rng), _odd_float(rng),
                                                _odd_float(rng))
    m.steps_assessed = rng.randrange(2**32)
    m.valid = rng.random() < 0.7
    m.status = rng.choice(['ok', 'fallen', '', 'no_valid_steps', 'bogus'])
    k = rng.randrange(4)
    if k == 0:
        what, stamp = _odd_stamp(rng, now)
        m.header.stamp = stamp
        return f'a report of no gait in flight with a {what}', m
    if k == 1:
        what, data = raw_mutant(rng, m)
        return f'raw: {what} (of a report of no gait in flight)', data
    return f'a report of no gait in flight ({m.gait_id[:16]!r}, fitness {m.fitness})', m


@lru_cache(maxsize=1)
def _start_gait():
    """The ERS-7 start gait as a GaitParameters message."""
    return gait_to_msg(load_gait(default_gait('ers7')))


def _bad_gait(rng: random.Random, now_ns: int) -> tuple[str, Any]:
    """A GaitParameters the engine must refuse, or (``far-future``) a valid one whose
    take-over stamp lies far ahead."""
    m = copy.deepcopy(_start_gait())
    m.gait_id = f'fuzz/bad{rng.randrange(10**6)}'
    names, values = list(m.names), list(m.values)
    j = rng.randrange(len(names))
    k = rng.randrange(10)
    if k == 0:
        m.values = values[:-1]
        return 'one value fewer than names', m
    if k == 1:
        names[j] = names[(j + 1) % len(names)]
        m.names = names
        return f'{names[j]} named twice', m
    if k == 2:
        names[j] = 'x' * rng.randrange(1, 200)
        m.names = names
        return 'an unknown parameter', m
    if k == 3:
        m.names, m.values = names[:j] + names[j + 1:], values[:j] + values[j + 1:]
        return f'{names[j]} missing', m
    if k == 4:
        values[j] = rng.choice([math.nan, math.inf, -math.inf])
        m.values = values
        return f'{names[j]} {values[j]}', m
    if k == 5:
        values[j] = rng.choice([1e9, -1e9, 1e300])
        m.values = values
        return f'{names[j]} {values[j]:g}, out of its bounds', m
    if k == 6:
        m.gait_id = ''
        return 'no gait id', m
    if k == 7:
        m.names, m.values = [], []
        return 'no parameters', m
    if k == 8:
        what, stamp = _odd_stamp(rng, now_ns * 1e-9)
        if _is_future(what):
            m.header.stamp = stamp
            return f'a valid gait taking over at a {what}', m
        values[j] = math.nan
        m.values, m.header.stamp = values, stamp
        return f'{names[j]} NaN, {what}', m
    values[j] = math.nan
    m.values = values
    what, data = raw_mutant(rng, m)
    return f'raw: {what} (of a gait with {names[j]} NaN)', data


class EngineGroup(Group):
    """fz_engine: the walking engine, accelerated, holding for the next gait, answering
    sensor batches of four frames with the four frames from the batch's last."""

    ns = 'fz_engine'
    surfaces = ('sensor_batch', 'cmd_vel', 'gait_parameters', 'fitness', 'fitness/progress')

    def specs(self, workdir: Path) -> list[NodeSpec]:
        return [self.on_sim_time('walking_engine', {
            'executor': 'events', 'hold_for_next_gait': True, 'handoff_delay': 1.0,
            'lookahead': 0, 'batch_frames': BATCH})]

    def run(self, camp: Campaign, inputs: Inputs) -> None:
        d = camp.driver
        self.camp, self.inputs, self.rng = camp, inputs, camp.rng
        self.proc = camp.proc(self, 'walking_engine')
        self.robot = load_robot('ers7')
        self.pub = {'sensor_batch': d.publisher(SensorBatch, self.topic('sensor_batch')),
                    'cmd_vel': d.publisher(Twist, self.topic('cmd_vel')),
                    'gait_parameters': d.publisher(GaitParameters, self.topic('gait_parameters'),
                                                   latched=True),
                    'fitness': d.publisher(FitnessReport, self.topic('fitness')),
                    'fitness/progress': d.publisher(FitnessProgress,
                                                    self.topic('fitness/progress'), latched=True),
                    'clock': d.publisher(Clock, self.topic('clock'))}
        self.answers = d.subscribe(JointTrajectory, self.topic('joint_command_batch'))
        self.phases = d.subscribe(StepPhaseBatch, self.topic('step_phase_batch'))
        _wait_connected(camp, self, dict.fromkeys(self.pub.values(), 1),
                        {'joint_command_batch': 1, 'step_phase_batch': 1})
        self.gaits = {'ers7_initial'}          # the ids the engine may walk
        self.current = 'ers7_initial'          # the newest gait it took
        self.requests = {(0.0, 0.0, 0.0)}      # the requests it may walk with
        self.gait_messages = 0                 # gaits it reads (each logs one line)
        self.gait_lines = 0
        self.probe = 0
        self.last_ns = int(WALK_START * SECOND_NS)   # the next sensor batch's last frame
        self.clock_ns = self.last_ns           # the engine's sim time, last published
        self.progress_ns = self.last_ns - FRAME_NS
        self._progress()
        for _ in range(20):                    # the warm-up: until a batch is answered
            out = self._answer(timeout=0.5)
            if out is not None:
                self.last_ns += len(out[0].points) * FRAME_NS
                break
            self.last_ns += BATCH * FRAME_NS
        camp.warm(self)
        while any(inputs.wanted(s) > 0 for s in self.surfaces):
            self._round()
        self._check_holds()

    # -- the valid traffic ---------------------------------------------------------------------

    def _progress(self, ns: int | None = None) -> None:
        self.progress_ns = self.progress_ns if ns is None else ns
        m = FitnessProgress()
        m.header.stamp = _ns_stamp(self.progress_ns)
        self.pub['fitness/progress'].publish(m)

    def _answer(self, timeout: float = ANSWER_TIMEOUT):
        """A valid sensor batch ending at ``last_ns``: the engine's answer (command batch and
        step phases stamped ``last_ns``), or None."""
        key = _ns_stamp(self.last_ns)
        del self.answers[:], self.phases[:]
        self.pub['clock'].publish(Clock(clock=key))     # the robot's time, as the bridge's
        self.clock_ns = self.last_ns
        self.pub['sensor_batch'].publish(_stamps_batch(self.last_ns))

        def answer():
            """The command batch and step phases of these frames: a batch stamped more than
            1 s behind the newest frame answered (a forged one: a robot restarted, to the
            engine) gets one command for the frame after it, without step phases."""
            for p in self.phases:
                if p.header.stamp == key:
                    for a in self.answers:
                        if a.header.stamp == key and len(a.points) == len(p.stamps):
                            return a, p
            return None
        if not self.camp.driver.spin_until(lambda: answer() is not None, timeout):
            return None
        return answer()

    def _step(self, *, progress: bool = True):
        """The next valid batch, answered and checked (with the assessor's progress kept
        within handoff_delay): the step phases of the answer."""
        if progress and self.last_ns - self.progress_ns > SECOND_NS // 2:
            self._progress(self.last_ns - FRAME_NS)
        out = self._answer()
        if out is None:
            self.camp.alive(self, self.inputs)
            self.inputs.fail(self.surfaces, f'{self.ns}: no answer to the valid sensor batch '
                                            f'ending at {self.last_ns * 1e-9:.3f} s')
        ans, ph = out
        self._check(ans, ph)
        self.last_ns += len(ans.points) * FRAME_NS
        return ph

    def _check(self, ans, ph) -> None:
        where = f'{self.ns}: the answer at {self.last_ns * 1e-9:.3f} s'
        reason = _why(lambda: validate_commands(
            joint_trajectory_to_commands(ans, JOINT_NAMES)[1], self.robot))
        if reason:
            self.inputs.fail(self.surfaces, f'{where}: {reason}')
        reqs = {tuple(ph.requested[3 * j:3 * j + 3]) for j in range(len(ph.gait_ids))}
        bad_gaits = set(ph.gait_ids) - self.gaits
        if bad_gaits or not reqs <= self.requests or not all(0 <= x <= 1 for x in ph.phase):
            self.inputs.fail(self.surfaces, f'{where} walks gaits {sorted(ph.gait_ids)} with '
                                            f'requests {sorted(reqs)}, phases {list(ph.phase)}')
        self.inputs.passed()

    # -- one round of inputs -------------------------------------------------------------------

    def _round(self) -> None:
        inputs, rng = self.inputs, self.rng
        sent_cmd = False
        for _ in range(8):
            if inputs.wanted('cmd_vel') <= 0:
                break
            what, m = _bad_cmd_vel(rng)
            reason, msg = typed(Twist, m)
            if msg is not None:
                reason = cmd_vel_refusal(msg)
                if reason is None:          # a corruption that reads as a valid request
                    self.requests.add(_twist3(msg))
            inputs.record('cmd_vel', what, reason)
            self.pub['cmd_vel'].publish(m)
            sent_cmd = True
        for _ in range(8):
            if inputs.wanted('fitness') <= 0:
                break
            what, m = _forged_report(rng, self.last_ns * 1e-9, [self.current])
            reason, msg = typed(FitnessReport, m)
            if msg is not None and msg.gait_id == self.current:
                continue                    # a corruption that names the current gait
            if msg is not None:             # another gait's: taken and ignored, if in time
                reason = _why(lambda: within_horizon(time_to_ns(msg.header.stamp) * 1e-9,
                                                     self.clock_ns * 1e-9, 'fitness report'))
            inputs.record('fitness', f'engine: {what}', reason)
            self.pub['fitness'].publish(m)
        prev = _stamps_batch(self.last_ns - BATCH * FRAME_NS)
        for _ in range(8):
            if inputs.wanted('sensor_batch') <= 0:
                break
            what, m = _bad_engine_batch(rng, self.last_ns, prev)
            if self.camp.excluded(what):
                continue
            data = _serialized(m)
            inputs.record('sensor_batch', f'engine: {what}',
                          verdict_engine_batch(data, self.clock_ns * 1e-9))
            self.pub['sensor_batch'].publish(data)
        for _ in range(4):
            if inputs.wanted('gait_parameters') <= 0:
                break
            what, m = _bad_gait(rng, self.last_ns)
            if self.camp.excluded(what):
                continue
            self._gait(what, m)
        if inputs.wanted('fitness/progress') > 0:
            what, m = self._bad_progress()
            if not self.camp.excluded(what):
                reason, msg = typed(FitnessProgress, m)
                if msg is not None:
                    clock = self.clock_ns * 1e-9
                    reason = _why(lambda: (
                        within_horizon(time_to_ns(msg.header.stamp) * 1e-9, clock,
                                       'fitness/progress'),
                        within_horizon(time_to_ns(msg.last_report_stamp) * 1e-9, clock,
                                       'fitness/progress report')))
                inputs.record('fitness/progress', what, reason)
                self.pub['fitness/progress'].publish(m)
        if not sent_cmd:
            self._step()
            return
        # a request of its own: the engine has read every cmd_vel before it once it walks it
        self.probe += 1
        want = (0.05 + 0.001 * (self.probe % 200), 0.0, 0.0)
        t = Twist()
        t.linear.x = want[0]
        self.requests.add(want)
        self.pub['cmd_vel'].publish(t)
        for _ in range(20):
            ph = self._step()
            if tuple(ph.requested[-3:]) == want:
                return
        inputs.fail(['cmd_vel'], f'{self.ns}: the request {want} never reached the engine')

    def _gait(self, what: str, m) -> None:
        """A gait. The engine logs a line for each gait it refuses by its values or takes:
        wait for it (its reader keeps one message). A gait refused for its stamp is told at
        most once a second (time sanity): the engine gets 20 ms for it."""
        reason, msg = typed(GaitParameters, m)
        logged = False
        if msg is not None:
            reason = _why(lambda: msg_to_gait(msg))
            logged = reason is not None
            if reason is None:
                reason = _why(lambda: time_to_ns(msg.header.stamp))
            if reason is None:
                take_over = time_to_ns(msg.header.stamp) * 1e-9
                ahead = take_over - self.clock_ns * 1e-9
                if ahead > STAMP_HORIZON + 1.0:           # + handoff_delay
                    reason = (f'rejected gait_parameters stamped {take_over:.3f} s: more than '
                              f'{STAMP_HORIZON + 1.0:g} s ahead of the node clock')
                else:
                    logged = True
                    self.gaits.add(msg.gait_id)
                    self.current = msg.gait_id
        self.inputs.record('gait_parameters', what, reason)
        self.gait_messages += logged
        self.pub['gait_parameters'].publish(m)
        if not logged:
            self.camp.driver.spin_for(0.02)
        elif not self.camp.driver.spin_until(
                lambda: self._count_gait_lines() >= self.gait_messages, poll=0.0005):
            self.camp.alive(self, self.inputs)
            self.inputs.fail(['gait_parameters'], f'{self.ns}: no log line for the gait '
                                                  f'({what})')

    def _count_gait_lines(self) -> int:
        for line in self.proc.new_lines():
            if 'rejected gait: ' in line or ' takes over at the first step start' in line:
                self.gait_lines += 1
        return self.gait_lines

    def _bad_progress(self) -> tuple[str, Any]:
        rng = self.rng
        m = FitnessProgress()
        m.header.stamp = _ns_stamp(self.progress_ns)
        m.last_report_gait_id = rng.choice(['', f'forged/{rng.randrange(10**6)}'])
        k = rng.randrange(3)
        if k == 0:
            what, stamp = _odd_stamp(rng, self.last_ns * 1e-9)
            m.header.stamp = stamp
            return f'progress with a {what}', m
        if k == 1:
            what, stamp = _odd_stamp(rng, self.last_ns * 1e-9)
            m.last_report_gait_id = f'forged/{rng.randrange(10**6)}'
            m.last_report_stamp = stamp
            return f'a report of no current gait with a {what}', m
        what, data = raw_mutant(rng, m)
        return f'raw: {what}', data

    # -- the holds after the inputs ------------------------------------------------------------

    def _check_holds(self) -> None:
        """The engine's two holds still work: no frame more than handoff_delay past the newest
        fitness/progress is answered until progress comes; no frame from the current gait's
        report + handoff_delay until the next gait comes, which then takes over."""
        inputs = self.inputs
        # the newest progress the engine read may be older than the last one sent (a forged
        # one after it took its place in the reader of depth 1): a fresh one, read before the
        # next answer
        self._progress(self.last_ns - FRAME_NS)
        self._step(progress=False)
        limit = self.progress_ns + SECOND_NS
        while self.last_ns <= limit:
            self._step(progress=False)
        if self._answer(timeout=0.3) is not None:
            inputs.fail(['fitness/progress'], f'{self.ns}: answered a frame at '
                                              f'{self.last_ns * 1e-9:.3f} s, more than 1 s past '
                                              f'the newest valid progress')
        self._progress(self.last_ns)
        if not self.camp.driver.spin_until(lambda: bool(self.answers)):
            inputs.fail(['fitness/progress'], f'{self.ns}: progress did not release the frame')
        self.last_ns += len(self.answers[-1].points) * FRAME_NS
        report = FitnessReport(gait_id=self.current, valid=True, status='ok', fitness=1.0)
        report.header.stamp = _ns_stamp(self.last_ns)
        hold_at = self.last_ns + SECOND_NS
        self.pub['fitness'].publish(report)
        self.camp.driver.spin_for(0.05)
        while self.last_ns < hold_at:
            self._step()
        if self._answer(timeout=0.3) is not None:
            inputs.fail(['fitness'], f'{self.ns}: walked past the report of {self.current} '
                                     f'+ handoff_delay without a next gait')
        nxt = gait_to_msg(dataclasses.replace(load_gait(default_gait('ers7')), gait_id='fuzz/next'),
                          stamp=_ns_stamp(hold_at))
        self.gaits.add('fuzz/next')
        self.pub['gait_parameters'].publish(nxt)
        if not self.camp.driver.spin_until(lambda: bool(self.answers)):
            inputs.fail(['gait_parameters'], f'{self.ns}: the next gait did not end the hold')
        self.last_ns += len(self.answers[-1].points) * FRAME_NS
        for _ in range(60):
            if 'fuzz/next' in self._step().gait_ids:
                return
        inputs.fail(['gait_parameters'], f'{self.ns}: the next gait never took over')


# --------------------------------------------------------------------------------------------
# fz_manager: the evolution manager
# --------------------------------------------------------------------------------------------

class ManagerGroup(Group):
    """fz_manager: the evolution manager of one robot (its own namespace), random search."""

    ns = 'fz_manager'
    surfaces = ('fitness',)

    def specs(self, workdir: Path) -> list[NodeSpec]:
        self.out_dir = workdir / 'manager-run'
        return [NodeSpec('evolution_manager', self.ns, {
            'out_dir': str(self.out_dir), 'run_id': 'fuzz', 'optimizer': 'random',
            'population_size': 4, 'timeout': 3600.0, 'seed': 0, 'handoff_delay': 1.0})]

    def run(self, camp: Campaign, inputs: Inputs) -> None:
        """Rounds of at most 40 forged reports (its reader keeps 50) and one valid report of
        the gait in flight, whose next dispatch shows that the manager read the round. The
        manager logs one "report ignored" line for each forged report it reads; in the end
        history.csv holds exactly the valid reports, told in order."""
        d, rng = camp.driver, camp.rng
        proc = camp.proc(self, 'evolution_manager')
        fr = d.publisher(FitnessReport, self.topic('fitness'))
        gaits = d.subscribe(GaitParameters, self.topic('gait_parameters'), latched=True)
        _wait_connected(camp, self, {fr: 1}, {'gait_parameters': 1})
        if not d.spin_until(lambda: bool(gaits), 30.0):
            camp.alive(self, inputs)
            inputs.fail(self.surfaces, f'{self.ns}: no first dispatch')
        camp.warm(self)
        told: list[tuple[str, float]] = []
        closed: list[str] = []
        t = WALK_START
        while inputs.wanted('fitness') > 0:
            in_flight = gaits[-1].gait_id
            round_: list[str] = []         # forged reports the manager reads, in order
            for _ in range(40):
                if inputs.wanted('fitness') <= 0:
                    break
                what, m = self._forged(rng, t, in_flight, closed)
                if camp.excluded(what):
                    continue
                reason, msg = typed(FitnessReport, m)
                if msg is not None:        # its stamp is read first, then it is judged
                    reason = _why(lambda: stamp_to_float(msg.header.stamp))
                if reason is None:
                    round_.append(what)
                else:
                    inputs.record('fitness', f'manager: {what}', reason)
                fr.publish(m)
            t += 1.0 + rng.random()
            fitness = round(0.5 + rng.random(), 6)
            good = FitnessReport(gait_id=in_flight, fitness=fitness, valid=True, status='ok',
                                 steps_assessed=5, assessed_seconds=2.0)
            good.header.stamp = float_to_stamp(t)
            n0 = len(gaits)
            fr.publish(good)
            if not d.spin_until(lambda: len(gaits) > n0):
                camp.alive(self, inputs)
                inputs.fail(self.surfaces, f'{self.ns}: no dispatch after the report of '
                                           f'{in_flight}')
            told.append((in_flight, fitness))
            closed.append(in_flight)
            take_over = stamp_to_float(gaits[-1].header.stamp)
            if abs(take_over - (stamp_to_float(good.header.stamp) + 1.0)) > 1e-6:
                inputs.fail(self.surfaces, f'{self.ns}: dispatched {gaits[-1].gait_id} to take '
                                           f'over at {take_over:.3f} s, not at the last valid '
                                           f'report + handoff_delay ({t + 1.0:.3f} s)')
            # the manager's line for each forged report it read, in order: its refusal
            reasons = [line.split('report ignored: ', 1)[1] for line in proc.new_lines()
                       if 'report ignored: ' in line]
            if len(reasons) != len(round_):
                inputs.fail(self.surfaces, f'{self.ns}: {len(reasons)} "report ignored" lines '
                                           f'for {len(round_)} forged reports read')
            for what, reason in zip(round_, reasons):
                inputs.record('fitness', f'manager: {what}', reason)
            inputs.passed()
        self.told = told

    @staticmethod
    def _forged(rng: random.Random, t: float, in_flight: str, closed: list[str]):
        """A report the manager must not tell: no gait in flight, a closed one, or the one in
        flight with a fitness that is not finite."""
        k = rng.randrange(5)
        if k == 0 and closed:
            what, m = _forged_report(rng, t, [in_flight])
            if isinstance(m, bytes):
                return what, m
            m.gait_id = rng.choice(closed)
            m.valid, m.fitness = True, 1.0
            return f'a closed gait told again ({m.gait_id})', m
        if k == 1:
            what, m = _forged_report(rng, t, [in_flight])
            if isinstance(m, bytes):
                return what, m
            m.gait_id, m.valid = in_flight, True
            m.fitness = rng.choice([math.nan, math.inf, -math.inf])
            return f'the gait in flight with fitness {m.fitness}', m
        return _forged_report(rng, t, [in_flight])

    def after_stop(self, camp: Campaign, inputs: Inputs) -> None:
        if not hasattr(self, 'told'):
            return
        rows = [(r['gait_id'], float(r['fitness'])) for r in run_files.told(run_files.read_history(
            self.out_dir / 'history.csv'))]
        if rows != self.told:
            for s in self.surfaces:
                camp.counts[s].fail(f'{self.ns}: history.csv told {rows[:5]}..., the valid '
                                    f'reports were {self.told[:5]}...')


# --------------------------------------------------------------------------------------------
# fz_bridge: the sensor bridge
# --------------------------------------------------------------------------------------------

def _bad_command(rng: random.Random, stamp_ns: int, targets, batch: bool) -> tuple[str, Any]:
    """A joint command (a JointTrajectory batch of 4 frames, or a JointState) the bridge
    must refuse, for a frame it is not waiting for; raw corruptions of such."""
    names = list(JOINT_NAMES)
    q = [list(map(float, targets)) for _ in range(BATCH if batch else 1)]
    j = rng.randrange(len(names))
    k = rng.randrange(9)
    what = ''
    if k == 0:
        names[j] = f'joint{rng.randrange(100)}'
        what = f'{JOINT_NAMES[j]} renamed to an unknown joint'
    elif k == 1:
        names[j] = names[(j + 1) % len(names)]
        what = f'{names[j]} named twice'
    elif k == 2:
        names = names[:-1]
        what = 'a joint missing'
    elif k == 3:
        q[-1][j] = rng.choice([math.nan, math.inf, -math.inf])
        what = f'{JOINT_NAMES[j]} {q[-1][j]}'
    elif k == 4:
        q[0][j] = rng.choice([5.0, -5.0, 1e300])
        what = f'{JOINT_NAMES[j]} {q[0][j]:g} rad, outside its limits'
    elif k == 5:
        q[0] = q[0][:-1]
        what = 'one target fewer than names'
    elif k == 6 and batch:
        what = 'points not one frame apart'
    elif k == 7 and batch:
        q = []
        what = 'no points'
    else:
        q[0][j] = math.nan
        what = f'{JOINT_NAMES[j]} NaN'
    if batch:
        m = JointTrajectory(joint_names=names)
        for i, row in enumerate(q):
            offset = (i * FRAME_NS) if what != 'points not one frame apart' else i * 3 * FRAME_NS
            pt = JointTrajectoryPoint(positions=row)
            pt.time_from_start.sec, pt.time_from_start.nanosec = divmod(offset, SECOND_NS)
            m.points.append(pt)
    else:
        m = JointState(name=names, position=q[0])
    m.header.stamp = _ns_stamp(stamp_ns)
    if rng.random() < 0.25:
        kind, data = raw_mutant(rng, m)
        return f'raw: {kind} (of a command with {what})', data
    return what, m


def bridge_refusal(data: bytes, batch: bool, robot) -> tuple[str, str | None]:
    """The bridge's answer to a command's bytes: ('reader', its raw reader's refusal), or
    ('checks', the refusal of the conversion and the joint checks against the robot's
    limits, which the bridge counts), or ('checks', None)."""
    reader = _readers()['joint_command_batch' if batch else 'joint_commands']
    views: list = []
    reason = _why(lambda: views.append(reader.read(on_the_wire(data))))
    if reason is not None:
        return 'reader', reason
    v = views[0]
    if batch:
        return 'checks', _why(lambda: validate_commands(
            joint_trajectory_to_commands(v, JOINT_NAMES)[1], robot))
    return 'checks', _why(lambda: validate_command(v.name, v.position, robot))



class BridgeGroup(Group):
    """fz_bridge: the sensor bridge with the simulated ERS-7, accelerated, waiting for each
    frame's command for good (no lock-step timeout)."""

    ns = 'fz_bridge'
    surfaces = ('joint_command_batch', 'joint_commands')

    def specs(self, workdir: Path) -> list[NodeSpec]:
        return [NodeSpec('sensor_bridge', self.ns, {
            'executor': 'events', 'lockstep_timeout': 3600.0, 'pause_wait': 0.0,
            'stamp_horizon': STAMP_HORIZON,
            'publish_ground_truth': False, 'batch_frames': BATCH, 'seed': 0})]

    def run(self, camp: Campaign, inputs: Inputs) -> None:
        """Rounds of at most 8 refused command batches and 8 refused per-frame commands (the
        readers keep 10), stamped for frames the bridge does not wait for, then the valid
        command for the frame it waits for, alternately a batch (four frames) and a per-frame
        command (one): the sensor batch that comes back shows the bridge read the round.
        After the stop its count of refused commands must be exactly the refusals here."""
        d, rng = camp.driver, camp.rng
        robot = load_robot('ers7')
        pose = [float(v) for v in standing_pose(robot)]
        pub = {'joint_command_batch': d.publisher(JointTrajectory,
                                                  self.topic('joint_command_batch')),
               'joint_commands': d.publisher(JointState, self.topic('joint_commands'))}
        frames = d.subscribe(SensorBatch, self.topic('sensor_batch'))
        _wait_connected(camp, self, dict.fromkeys(pub.values(), 1), {'sensor_batch': 1})
        out = EngineMessages(JOINT_NAMES)
        self.expected_rejected = 0

        def waiting() -> int | None:
            return time_to_ns(frames[-1].stamps[-1]) if frames else None

        def answer(k: int, tries: int = 1) -> None:
            """The valid command for the frame waited for, and the batch that comes back
            (``tries``: sent again while none comes, the links coming up)."""
            t = waiting()
            n0 = len(frames)
            for _ in range(tries):
                if k % 2 == 0:
                    pub['joint_command_batch'].publish(out.command_batch([pose] * BATCH,
                                                                         stamp=_ns_stamp(t)))
                else:
                    pub['joint_commands'].publish(out.command(pose, stamp=_ns_stamp(t)))
                if d.spin_until(lambda: len(frames) > n0 and waiting() > t,
                                ANSWER_TIMEOUT / tries):
                    break
            else:
                camp.alive(self, inputs)
                inputs.fail(self.surfaces, f'{self.ns}: no frame after the valid command for '
                                           f'{t * 1e-9:.3f} s')
            inputs.passed()

        # the first command restarts the robot at START_TIME: sent for the newest frame of
        # the free run (one frame every 20 ms) until the restarted robot's frames come
        start_ns = int(START_TIME * SECOND_NS)
        d.spin_until(lambda: bool(frames), 30.0)
        for _ in range(100):
            if not frames or waiting() >= start_ns:
                break
            pub['joint_command_batch'].publish(out.command_batch([pose] * BATCH,
                                                                 stamp=_ns_stamp(waiting())))
            d.spin_until(lambda: waiting() >= start_ns, 0.3)
        if not frames or waiting() < start_ns:
            camp.alive(self, inputs)
            inputs.fail(self.surfaces, f'{self.ns}: the first command did not start the robot')
        answer(0, tries=5)
        camp.warm(self)
        k = 0
        while any(inputs.wanted(s) > 0 for s in self.surfaces):
            t = waiting()
            for surface, batch in (('joint_command_batch', True), ('joint_commands', False)):
                for _ in range(8):
                    if inputs.wanted(surface) <= 0:
                        break
                    far = rng.random() < 0.1
                    stamp = t + (rng.choice([3600, 36000, 10**6]) * SECOND_NS if far else
                                 rng.choice([-1, -2, -40, 1, 2, 3, 50]) * FRAME_NS)
                    if far and rng.random() < 0.5:
                        what = 'a valid command'
                        m = (out.command_batch([pose] * BATCH, stamp=_ns_stamp(stamp)) if batch
                             else out.command(pose, stamp=_ns_stamp(stamp)))
                    else:
                        what, m = _bad_command(rng, stamp, pose, batch)
                    if far:
                        what += f' for a far-future frame (+{(stamp - t) * 1e-9:g} s)'
                        if camp.excluded(what):
                            continue
                    data = _serialized(m)
                    stage, reason = bridge_refusal(data, batch, robot)
                    if stage == 'checks':
                        # the bridge counts a refusal by its checks, and one of a stamp
                        # beyond its newest frame + the horizon
                        self.expected_rejected += reason is not None
                        if far:
                            self.expected_rejected += 1
                            reason = reason or (f'a command stamped more than '
                                                f'{STAMP_HORIZON:g} s ahead of the robot\'s '
                                                f'newest frame')
                    if reason is None:
                        continue            # a corruption that reads as a valid command
                    inputs.record(surface, what, reason)
                    pub[surface].publish(data)
            answer(k)
            k += 1
        self.done = True

    def after_stop(self, camp: Campaign, inputs: Inputs) -> None:
        """The bridge's own count, logged when it stops: the refused commands it read."""
        if not getattr(self, 'done', False):
            return
        text = camp.proc(self, 'sensor_bridge').text()
        m = re.search(r'(\d+) frames published, (\d+) commands rejected', text)
        if m is None or int(m.group(2)) != self.expected_rejected:
            for s in self.surfaces:
                camp.counts[s].fail(f'{self.ns}: the bridge counted '
                                    f'{m.group(2) if m else "no"} rejected commands, '
                                    f'{self.expected_rejected} reached its checks')


# --------------------------------------------------------------------------------------------
# fz_clock: the motion requester on sim time
# --------------------------------------------------------------------------------------------

def _bad_clock(rng: random.Random, now: float) -> tuple[str, Any]:
    k = rng.randrange(4)
    if k == 0:
        kind, data = raw_mutant(rng, Clock(clock=float_to_stamp(now)), fixed_size=True)
        return f'raw: {kind}', data
    if k == 1:
        return 'negative seconds', Clock(clock=Time(sec=-rng.randrange(1, 2**31),
                                                    nanosec=rng.randrange(10**9)))
    what, stamp = _odd_stamp(rng, now)
    return what, Clock(clock=stamp)


def clock_refusal(msg) -> str | None:
    """What rclpy's time source does with a /clock message: Time.from_msg refuses a negative
    time (ValueError, in the callback itself: nodes.common.InputGuard drops it)."""
    return _why(lambda: RosTime.from_msg(msg.clock))


class ClockGroup(Group):
    """fz_clock: the motion requester with use_sim_time (the learn graph's: events executor),
    its /clock remapped into the namespace; its timer publishes cmd_vel every 0.04 s of sim
    time."""

    ns = 'fz_clock'
    surfaces = ('clock',)
    allowed_errors = ('ValueError',)      # rclpy's Time refusing a negative /clock

    def specs(self, workdir: Path) -> list[NodeSpec]:
        return [NodeSpec('motion_requester', self.ns, {
            'executor': 'events', 'use_sim_time': True, 'rate': 25.0, 'scenario': 'forward'},
            remappings=(('/clock', f'/{self.ns}/clock'),))]

    def run(self, camp: Campaign, inputs: Inputs) -> None:
        """Rounds of one forged clock (the time source keeps one message) and then the valid
        clock one timer period on: a cmd_vel must follow, with the scenario's request. The
        clock stays 0.04 s ahead of the last tick."""
        d, rng = camp.driver, camp.rng
        pub = d.publisher(Clock, self.topic('clock'))
        cmds = d.subscribe(Twist, self.topic('cmd_vel'))
        _wait_connected(camp, self, {pub: 1}, {'cmd_vel': 1})
        want = tuple(float(v) for v in as_fast_as_possible('ers7'))
        t = 10.0

        def tick() -> None:
            """The valid clock a period on, twice (after a forged clock ahead rcl restarts
            the timer's period at the jump back), and on until the timer runs."""
            nonlocal t
            n0 = len(cmds)
            for k in range(40):
                t += 0.04
                pub.publish(Clock(clock=float_to_stamp(t)))
                if k and d.spin_until(lambda: len(cmds) > n0, 0.02):
                    break
                d.spin_for(0.0005)
            else:
                camp.alive(self, inputs)
                inputs.fail(self.surfaces, f'{self.ns}: no cmd_vel after the valid clock up '
                                           f'to {t:.2f} s')
            got = [_twist3(c) for c in cmds[n0:]]
            if any(g != want for g in got):
                inputs.fail(self.surfaces, f'{self.ns}: requested {got}, the scenario {want}')
            inputs.passed()
        for _ in range(5):
            tick()
        camp.warm(self)
        while inputs.wanted('clock') > 0:
            what, m = _bad_clock(rng, t)
            if camp.excluded(what):
                continue
            reason, msg = typed(Clock, m)
            if msg is not None:
                reason = clock_refusal(msg)
            inputs.record('clock', what, reason)
            pub.publish(m)
            d.spin_for(0.001)
            tick()


# --------------------------------------------------------------------------------------------
# The surfaces
# --------------------------------------------------------------------------------------------

GROUPS: tuple[type[Group], ...] = (BatchGroup, FramesGroup, EngineGroup, ManagerGroup,
                                   BridgeGroup, ClockGroup)


def fuzz_topics(rng: random.Random, n: int, workdir: Path,
                surfaces: Sequence[str] | None = None, *, exclude: Sequence[str] = (),
                measured: dict[str, Any] | None = None) -> list[FuzzCount]:
    """``n`` malformed inputs for each of ``surfaces`` (default: all, in SURFACES' order) on
    every node that reads it, the groups' nodes started once in a leased domain; the counts
    in that order. ``exclude``: kinds of input left out (a word of their description, e.g.
    ``far-future``). ``measured`` gets each group's seconds and each node's VmRSS (KiB)
    after its warm-up and after its inputs."""
    names = list(SURFACES) if surfaces is None else list(surfaces)
    unknown = sorted(set(names) - set(SURFACES))
    if unknown:
        raise ValueError(f'no fuzzing surface {unknown} (known: {", ".join(SURFACES)})')
    with leased_domain() as domain_id:
        camp = Campaign(rng, n, Path(workdir), names, domain_id, exclude)
        counts = camp.run()
    if measured is not None:
        measured['seconds'] = dict(camp.seconds)
        measured['rss_kib'] = {label: [p.rss_warm, p.rss_final]
                               for label, p in camp.procs.items()}
    return counts


def _surface(name: str) -> Surface:
    def fuzz(rng: random.Random, n: int, workdir: Path) -> FuzzCount:
        return fuzz_topics(rng, n, workdir, [name])[0]
    fuzz.__doc__ = f'``n`` malformed inputs on {name} for each node that reads it.'
    return fuzz


#: every topic a node subscribes to, and the assessor's pause service, in the groups' order
SURFACES: dict[str, Surface] = {
    name: _surface(name) for name in dict.fromkeys(s for g in GROUPS for s in g.surfaces)}
