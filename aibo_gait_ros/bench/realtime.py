"""Benchmark of real-time mode: how fast the walking engine answers the robot's frames.

The sensor bridge runs the simulated robot at 125 Hz of the wall clock, as a real robot
sends its frames, and publishes a sensor batch every ``batch_frames`` frames; the walking
engine (its own process, pace sensor_batch) answers each batch with the joint commands of
the frames to come, and the motion requester (its own process) asks for forward walking.
The bridge runs inside this process, so its own measurements are read directly: the latency
from publishing a sensor batch to receiving the command batch answering it (steady clock,
the bridge's ``LatencyStats``), and the frames missed — stepped without the command for
their predecessor, because it came too late or not at all (``RealtimeCommands``). Batch 1
(a round trip every frame) and the default batch 4 run one after the other in the same
invocation, batch 1 being the baseline. The goal is p99 below 2 ms with no frame missed.
"""
from __future__ import annotations

import os
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from aibo_gait_ros.core.robot.config import FRAME_DT
from aibo_gait_ros.learn.graph import NodeSpec


def _start(spec: NodeSpec, tmp: Path, env: dict[str, str]) -> subprocess.Popen:
    from aibo_gait_ros.learn.supervisor import executable_path
    params = tmp / spec.params_file_name()
    params.write_text(spec.params_yaml())
    log = open(tmp / f'{spec.executable}.log', 'w')
    return subprocess.Popen([str(executable_path(spec.executable)), '--ros-args',
                             *spec.ros_args(params)], env=env, stdout=log,
                            stderr=subprocess.STDOUT, cwd=tmp)


def run_batch(batch_frames: int, seconds: float, robot: str = 'ers7',
              domain_id: int | None = None) -> dict[str, Any]:
    """``seconds`` of real-time walking with batches of ``batch_frames``; the bridge's figures."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from aibo_gait_ros.nodes.sensor_bridge import SensorBridge
    domain = domain_id if domain_id is not None else 60 + (os.getpid() + batch_frames) % 40
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    common = {'executor': 'events', 'robot': robot}
    with tempfile.TemporaryDirectory(prefix='aibo_bench_realtime_') as tmp_name:
        tmp = Path(tmp_name)
        procs = [_start(NodeSpec('walking_engine', '', {
                     **common, 'clock_mode': 'realtime', 'batch_frames': batch_frames}), tmp, env),
                 _start(NodeSpec('motion_requester', '', {
                     **common, 'scenario': 'forward', 'rate': 25.0}), tmp, env)]
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        try:
            bridge = SensorBridge(context=context, parameter_overrides=[
                Parameter('clock_mode', value='realtime'),
                Parameter('robot', value=robot),
                Parameter('batch_frames', value=batch_frames)])
            executor = EventsExecutor(context=context)
            executor.add_node(bridge)
            # until the engine answers (its process starting, DDS discovery), then measure
            deadline = time.monotonic() + 60.0
            while not bridge.started and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.1)
            if not bridge.started:
                raise RuntimeError('the walking engine never answered: '
                                   + (tmp / 'walking_engine.log').read_text()[-2000:])
            executor.spin_once(timeout_sec=1.0)
            frames0, missed0 = bridge.frames, bridge.realtime.missed
            bridge.latency.samples.clear()
            t0 = time.monotonic()
            while time.monotonic() - t0 < seconds:
                executor.spin_once(timeout_sec=0.1)
            wall = time.monotonic() - t0
            lat = bridge.latency.summary()
            frames = bridge.frames - frames0
            missed = bridge.realtime.missed - missed0
            executor.remove_node(bridge)
            bridge.close()
            bridge.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)
            for p in procs:
                p.terminate()
            for p in procs:
                try:
                    p.wait(10.0)
                except subprocess.TimeoutExpired:
                    p.kill()
    return {
        'batch_frames': batch_frames,
        'wall_seconds': wall,
        'frames': frames,
        'frames_expected': int(wall / FRAME_DT),
        'frames_missed': missed,
        'batches_answered': lat['count'],
        'latency_p50_ms': lat['p50'] * 1e3,
        'latency_p99_ms': lat['p99'] * 1e3,
        'latency_max_ms': lat['max'] * 1e3,
    }


def run(seconds: float = 60.0, robot: str = 'ers7') -> dict[str, Any]:
    """Batch 1 (the baseline), then batch 4, each for ``seconds`` of real time."""
    one = run_batch(1, seconds, robot)
    four = run_batch(4, seconds, robot)
    return {
        'benchmark': 'realtime',
        'robot': robot,
        'seconds': seconds,
        'goal': 'latency p99 < 2 ms, no frame missed',
        'baseline': 'batch 1: a sensor frame and its command every 8 ms',
        'batch_1': one,
        'batch_4': four,
        'p99_ratio_batch4_to_batch1': four['latency_p99_ms'] / one['latency_p99_ms'],
    }


def summary(result: dict[str, Any]) -> str:
    lines = [f"realtime ({result['robot']}, {result['seconds']:g} s each, goal "
             f"{result['goal']}):"]
    for key in ('batch_1', 'batch_4'):
        r = result[key]
        lines.append(f"  batch {r['batch_frames']}: latency p50 {r['latency_p50_ms']:.2f} ms, "
                     f"p99 {r['latency_p99_ms']:.2f} ms, max {r['latency_max_ms']:.2f} ms over "
                     f"{r['batches_answered']} batches; {r['frames']} frames "
                     f"({r['frames_expected']} at 125 Hz), {r['frames_missed']} missed")
    return '\n'.join(lines)
