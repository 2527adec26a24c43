"""Start a node graph as separate processes, restart a node that dies, stop it cleanly.

Each node runs as ``<prefix>/lib/aibo_gait_ros/<executable> --ros-args ...`` — exactly what
``ros2 run`` would start — with its own log file. A node that exits while the graph runs is
restarted after a back-off (0.2 s times its restarts, at most 2 s; :meth:`Supervisor.poll` never
sleeps), with its spec's ``restart_parameters`` (the evolution manager resumes its run), at most
``max_restarts`` times in a row: a node that had run for ``STABLE_SECONDS`` before it died
starts a new count. Exit code 2 is a node's configuration error (its one-line reason is the
last line of its log): it is not retried, it ends the run with that reason. ``stop()`` sends
SIGINT (a clean rclpy shutdown, the manager's checkpoint kept), then SIGTERM, then SIGKILL.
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


#: s a node must have run before it died for its restarts to count from zero again
STABLE_SECONDS = 60.0
#: a node's exit code for a configuration error (nodes.common.run_node): not retried
CONFIG_ERROR = 2


@dataclass
class Managed:
    spec: NodeSpec
    cmd: list[str]
    log_path: Path
    restart_cmd: list[str] | None = None   # with the spec's restart_parameters
    proc: subprocess.Popen | None = None
    restarts: int = 0
    started_at: float = 0.0
    restart_at: float | None = None        # monotonic time of the restart due
    log: object = field(default=None, repr=False)


def last_line(path: Path, limit: int = 8192) -> str:
    """The last non-empty line of a log file (a node's one-line reason), '' if none."""
    try:
        with open(path, 'rb') as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - limit))
            lines = f.read().decode('utf-8', 'replace').splitlines()
    except OSError:
        return ''
    return next((ln.strip() for ln in reversed(lines) if ln.strip()), '')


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
            exe = str(executable_path(spec.executable))
            cmd = [exe, '--ros-args', *spec.ros_args(pf)]
            restart_cmd = None
            if spec.restart_parameters:
                rf = params_dir / (spec.params_file_name()[:-5] + '.restart.yaml')
                rf.write_text(spec.params_yaml(restart=True))
                restart_cmd = [exe, '--ros-args', *spec.ros_args(rf)]
            log = logs_dir / (spec.params_file_name()[:-5] + '.log')
            self.nodes.append(Managed(spec, cmd, log, restart_cmd))
        self.stopping = False

    def _spawn(self, m: Managed, *, restart: bool = False) -> None:
        if m.log is not None:
            m.log.close()
        cmd = m.restart_cmd if restart and m.restart_cmd else m.cmd
        m.log = open(m.log_path, 'a')
        m.log.write(f'--- start {time.strftime("%H:%M:%S")}: {" ".join(cmd)}\n')
        m.log.flush()
        m.restart_at = None
        m.proc = subprocess.Popen(cmd, stdout=m.log, stderr=subprocess.STDOUT,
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
        """Restart every node that has exited, once its back-off has passed (call this
        regularly while the graph runs); SupervisorError for a configuration error or a node
        that keeps dying."""
        if self.stopping:
            return
        now = time.monotonic()
        for m in self.nodes:
            if m.restart_at is not None:
                if now >= m.restart_at:
                    self._spawn(m, restart=True)
                continue
            if m.proc is None or m.proc.poll() is None:
                continue
            code = m.proc.returncode
            if code == CONFIG_ERROR:
                reason = last_line(m.log_path) or f'see {m.log_path}'
                raise SupervisorError(f'{m.spec.label} stopped on a configuration error: '
                                      f'{reason}')
            if now - m.started_at >= STABLE_SECONDS:
                m.restarts = 0                  # it had been running well: a fresh count
            if m.restarts >= self.max_restarts:
                raise SupervisorError(f'{m.spec.label} exited with code {code} '
                                      f'{m.restarts + 1} times; see {m.log_path}')
            m.restarts += 1
            self.on_event(f'{m.spec.label} exited with code {code}; restarting '
                          f'({m.restarts}/{self.max_restarts})')
            m.restart_at = now + min(2.0, 0.2 * m.restarts)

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
