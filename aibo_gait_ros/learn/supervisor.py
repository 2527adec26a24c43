"""Start a node graph as separate processes, restart a node that dies, stop it cleanly.

Each node runs as ``<prefix>/lib/aibo_gait_ros/<executable> --ros-args ...`` — exactly what
``ros2 run`` would start — with its own log file. A node that exits while the graph runs is
restarted (with a back-off, at most ``max_restarts`` times); ``stop()`` sends SIGINT (a clean
rclpy shutdown, the manager's checkpoint kept), then SIGTERM, then SIGKILL.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from aibo_gait_ros.core.errors import AiboGaitError
from aibo_gait_ros.learn.graph import NodeSpec


def _die_with_parent() -> None:
    """In the child: get SIGINT when the supervisor dies (even by kill -9), so no node
    outlives ``aibo-gait learn``."""
    try:
        import ctypes
        libc = ctypes.CDLL('libc.so.6', use_errno=True)
        libc.prctl(1, signal.SIGINT)    # PR_SET_PDEATHSIG
    except OSError:
        pass


class SupervisorError(AiboGaitError):
    """A node cannot be started, or keeps dying."""


def executable_path(name: str) -> Path:
    """Where ``ros2 run aibo_gait_ros <name>`` finds the node: the ament prefix's lib/."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    for prefix in prefixes + [sys.prefix]:
        p = Path(prefix) / 'lib' / 'aibo_gait_ros' / name
        if p.is_file() and os.access(p, os.X_OK):
            return p
    raise SupervisorError(f'no executable {name!r} under lib/aibo_gait_ros of '
                          f'{", ".join(prefixes + [sys.prefix])}: is the package installed?')


@dataclass
class Managed:
    spec: NodeSpec
    cmd: list[str]
    log_path: Path
    proc: subprocess.Popen | None = None
    restarts: int = 0
    started_at: float = 0.0
    log: object = field(default=None, repr=False)


class Supervisor:
    """Runs the node processes of a graph."""

    def __init__(self, specs: Sequence[NodeSpec], run_dir: Path, *,
                 env: dict[str, str] | None = None, max_restarts: int = 5,
                 on_event: Callable[[str], None] | None = None) -> None:
        self.run_dir = run_dir
        self.env = dict(os.environ if env is None else env)
        self.env.setdefault('PYTHONUNBUFFERED', '1')
        self.max_restarts = max_restarts
        self.on_event = on_event or (lambda _m: None)
        self.nodes: list[Managed] = []
        params_dir, logs_dir = run_dir / 'params', run_dir / 'logs'
        params_dir.mkdir(parents=True, exist_ok=True)
        logs_dir.mkdir(parents=True, exist_ok=True)
        for spec in specs:
            pf = params_dir / spec.params_file_name()
            pf.write_text(spec.params_yaml())
            cmd = [str(executable_path(spec.executable)), '--ros-args', *spec.ros_args(pf)]
            log = logs_dir / (spec.params_file_name()[:-5] + '.log')
            self.nodes.append(Managed(spec, cmd, log))
        self.stopping = False

    def _spawn(self, m: Managed) -> None:
        if m.log is not None:
            m.log.close()
        m.log = open(m.log_path, 'a')
        m.log.write(f'--- start {time.strftime("%H:%M:%S")}: {" ".join(m.cmd)}\n')
        m.log.flush()
        m.proc = subprocess.Popen(m.cmd, stdout=m.log, stderr=subprocess.STDOUT,
                                  stdin=subprocess.DEVNULL, env=self.env,
                                  start_new_session=True, preexec_fn=_die_with_parent)
        m.started_at = time.monotonic()

    def start(self) -> None:
        for m in self.nodes:
            self._spawn(m)

    def node(self, executable: str, namespace: str = '') -> Managed:
        for m in self.nodes:
            if m.spec.executable == executable and m.spec.namespace == namespace:
                return m
        raise KeyError(f'{namespace}/{executable}')

    def poll(self) -> None:
        """Restart every node that has exited (call this regularly while the graph runs)."""
        if self.stopping:
            return
        for m in self.nodes:
            if m.proc is None or m.proc.poll() is None:
                continue
            code = m.proc.returncode
            if m.restarts >= self.max_restarts:
                raise SupervisorError(f'{m.spec.label} exited with code {code} '
                                      f'{m.restarts + 1} times; see {m.log_path}')
            m.restarts += 1
            self.on_event(f'{m.spec.label} exited with code {code}; restarting '
                          f'({m.restarts}/{self.max_restarts})')
            time.sleep(min(2.0, 0.2 * m.restarts))
            self._spawn(m)

    def stop(self, timeout: float = 10.0) -> None:
        """SIGINT to all (manager first, so its checkpoint is the last word), then escalate."""
        self.stopping = True
        order = sorted(self.nodes, key=lambda m: m.spec.executable != 'evolution_manager')
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = [m for m in order if m.proc is not None and m.proc.poll() is None]
            if not alive:
                break
            for m in alive:
                try:
                    os.killpg(m.proc.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait
            for m in alive:
                try:
                    m.proc.wait(max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for m in self.nodes:
            if m.log is not None:
                m.log.close()
                m.log = None
