"""Test harness: isolated DDS domains, rclpy contexts, and real node processes.

Every test that touches DDS gets a ROS_DOMAIN_ID of its own, allocated machine-wide
with a lock file (so parallel test sessions never share one), and loopback-only DDS:
discovery LOCALHOST carried out by the loopback profile of ``aibo-gait``
(``config/dds/loopback.xml``), which binds every DDS socket to 127.0.0.1.
"""
from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

@dataclass
class DomainLease:
    domain_id: int
    _held: contextlib.ExitStack

    def release(self) -> None:
        self._held.close()


def lease_domain() -> DomainLease:
    """A ROS_DOMAIN_ID that no other process on this machine holds right now (the pool of
    aibo_gait_ros.bench._domains, shared with the benchmarks), until :meth:`DomainLease.release`."""
    from aibo_gait_ros.bench._domains import leased_domain
    held = contextlib.ExitStack()
    return DomainLease(held.enter_context(leased_domain()), held)


def loopback_env(env: dict[str, str]) -> dict[str, str]:
    """Make ``env`` loopback-only DDS, whatever DDS settings it held: discovery LOCALHOST
    and the loopback profile (cli.apply_loopback_profile), none of the user's own discovery
    or profile settings (cli.USER_DDS). Mutates and returns ``env``."""
    from aibo_gait_ros.cli import USER_DDS, apply_loopback_profile
    for k in USER_DDS:
        env.pop(k, None)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    apply_loopback_profile(env)
    return env


def ros_env(domain_id: int, extra: dict[str, str] | None = None) -> dict[str, str]:
    """The environment for a node process of a test: loopback-only DDS, own domain."""
    env = dict(os.environ)
    if extra:
        env.update(extra)
    loopback_env(env)
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('AMENT_PREFIX_PATH', sys.prefix)
    env['PYTHONUNBUFFERED'] = '1'
    return env


def package_prefix() -> Path:
    """Where `ros2 run` would look: the ament index prefix of aibo_gait_ros."""
    from ament_index_python.packages import get_package_prefix
    return Path(get_package_prefix('aibo_gait_ros'))


def executable(name: str) -> Path:
    """`ros2 run aibo_gait_ros <name>`'s lookup: <prefix>/lib/aibo_gait_ros/<name>."""
    p = package_prefix() / 'lib' / 'aibo_gait_ros' / name
    if not (p.is_file() and os.access(p, os.X_OK)):
        raise FileNotFoundError(f'no executable {name!r} at {p}')
    return p


@dataclass
class NodeProcess:
    """A node started as a real subprocess; output goes to a log file."""

    name: str
    proc: subprocess.Popen
    log_path: Path
    _log: object = field(repr=False, default=None)

    def output(self) -> str:
        with contextlib.suppress(OSError):
            return self.log_path.read_text(errors='replace')
        return ''

    def alive(self) -> bool:
        return self.proc.poll() is None

    def wait_for_output(self, text: str, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if not self.alive():
                return text in self.output()
            time.sleep(0.05)
        return False

    def stop(self, timeout: float = 10.0) -> int:
        """SIGINT (a clean rclpy shutdown), then SIGTERM, then SIGKILL."""
        if self.alive():
            for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0),
                              (signal.SIGKILL, 3.0)):
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.proc.pid, sig)
                try:
                    self.proc.wait(wait)
                    break
                except subprocess.TimeoutExpired:
                    continue
        if self._log is not None:
            self._log.close()
            self._log = None
        return self.proc.returncode

    def kill(self) -> None:
        """kill -9, as a crash would."""
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(5.0)


def start_node(exe: str | Sequence[str], *, domain_id: int, log_dir: Path,
               args: Sequence[str] = (), ros_args: Sequence[str] = (),
               env: dict[str, str] | None = None, name: str | None = None) -> NodeProcess:
    """Start `ros2 run aibo_gait_ros <exe> [args] --ros-args [ros_args]` as a process.

    ``exe`` is a package executable name, or a full command list (e.g. a Python script).
    """
    cmd = [str(executable(exe))] if isinstance(exe, str) else list(exe)
    cmd += list(args)
    if ros_args:
        cmd += ['--ros-args', *ros_args]
    label = name or (exe if isinstance(exe, str) else Path(exe[-1]).stem)
    log_dir.mkdir(parents=True, exist_ok=True)
    log_path = log_dir / f'{label}.log'
    log = open(log_path, 'w')
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                            env=ros_env(domain_id, env), start_new_session=True)
    return NodeProcess(label, proc, log_path, log)


class RosTestContext:
    """An isolated rclpy context and executor for one test (rclpy test_client.py style)."""

    def __init__(self, domain_id: int):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.nodes: list = []

    def node(self, name: str, **kw):
        import rclpy
        n = rclpy.create_node(name, context=self.context, **kw)
        self.executor.add_node(n)
        self.nodes.append(n)
        return n

    def spin_until(self, predicate: Callable[[], bool], timeout: float) -> bool:
        """Spin until predicate() is true or the monotonic deadline passes."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        import rclpy
        for n in self.nodes:
            self.executor.remove_node(n)
            n.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


@contextlib.contextmanager
def ros_context(domain_id: int) -> Iterator[RosTestContext]:
    ctx = RosTestContext(domain_id)
    try:
        yield ctx
    finally:
        ctx.close()
