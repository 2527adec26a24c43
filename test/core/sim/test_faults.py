"""AiboSim faults: falling over, and the ERS-7's overload power-off."""
from __future__ import annotations

import numpy as np

from aibo_gait_ros.core.robot.config import load_robot
from aibo_gait_ros.core.sim import AiboSim, FaultOptions, SimOptions, standing_pose


def test_fall_detectable_from_accelerometer() -> None:
    """A fall injected at 0.3 s tips the robot over: the fallen flag is set and gravity leaves
    the accelerometer's +z axis by more than 60° (a_z < |a|·cos 60°, the fitness assessor's
    fall_tilt; 9.81 along +z standing). With the plastic shell's friction 0.4 the shove rolls
    the robot over onto its back (a_z ≈ −8.8 m/s²); with 0.9 it stopped on its side."""
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=0, options=SimOptions(faults=FaultOptions(fall_at=0.3)))
    q0 = standing_pose(robot)
    sim.reset(q0)
    frames = [sim.step(q0) for _ in range(250)]
    assert frames[0].truth is not None and not frames[0].truth.fallen
    last = frames[-1]
    assert last.truth is not None and last.truth.fallen
    acc = np.mean([f.acceleration for f in frames[-25:]], axis=0)
    assert acc[2] < 0.5 * np.linalg.norm(acc) and np.linalg.norm(acc) > 8.0


def _jam(sim: AiboSim, q0: np.ndarray, frames: int) -> list[bool]:
    """Command the lf rotator to jump ±1 rad every frame (a jammed, saturated servo: 1 rad ×
    kp 10 N·m/rad is 5× the 2 N·m limit, and the leg cannot follow in 8 ms). Every 2 frames
    was not enough once the plastic cowling slid at friction 0.4: the leg then reached its
    target now and then and the torque dropped below the limit."""
    alive = []
    f = sim.step(q0)
    for k in range(frames):
        q = q0.copy()
        if f.alive:
            q[0] += 1.0 if k % 2 else -1.0
        f = sim.step(q)
        alive.append(f.alive)
    return alive


def test_overload_power_off_and_restart() -> None:
    """With the overload fault on, a saturated leg powers the robot off: frames report
    alive=False for power_off_time + settle_time, then the robot is back, standing."""
    robot = load_robot('ers7')
    opts = SimOptions(faults=FaultOptions(overload=True, overload_time=0.2, power_off_time=0.5))
    sim = AiboSim(robot, seed=0, options=opts)
    q0 = standing_pose(robot)
    sim.reset(q0)
    alive = np.array(_jam(sim, q0, 500))
    assert sim.power_offs >= 1
    off = np.nonzero(~alive)[0]
    first_off = off[0]
    back = first_off + np.nonzero(alive[first_off:])[0][0]
    # off for 0.5 s plus the 1.0 s settle of the restart (SimOptions default), in 8 ms frames
    assert abs((back - first_off) * 0.008 - 1.5) < 0.02
    sim2 = AiboSim(robot, seed=0, options=opts)
    sim2.reset(q0)
    sim2.power_off(0.1)
    frames = [sim2.step(q0) for _ in range(int(1.2 / 0.008))]
    assert not frames[0].alive and frames[-1].alive
    assert frames[-1].truth is not None and not frames[-1].truth.fallen
    assert frames[-1].truth.body_height > 0.1


def test_faults_off_by_default() -> None:
    """Without fault options the same jam never powers the robot off (and the ERS-210 has
    no overload power-off in its yaml)."""
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=0)
    q0 = standing_pose(robot)
    sim.reset(q0)
    assert all(_jam(sim, q0, 200))
    assert load_robot('ers210').overload_time is None
