"""AiboSim determinism: same seed and commands give a bit-identical sensor stream."""
from __future__ import annotations

import numpy as np

from aibo_gait_ros.core.robot.config import load_robot
from aibo_gait_ros.core.sim import AiboSim, standing_pose
from simtools import trot


def _stream(seed: int, frames: int = 300) -> tuple[np.ndarray, np.ndarray]:
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=seed)
    q0 = standing_pose(robot)
    sim.reset(q0)
    sensors, truth = [], []
    for k in range(frames):
        f = sim.step(trot(q0, (k + 1) * 0.008, 0.25))
        assert f.truth is not None
        sensors.append(np.concatenate([[f.stamp], f.joint_positions, f.paw_contacts,
                                       f.acceleration, [f.back_switch, f.alive]]))
        truth.append(np.concatenate([f.truth.position, f.truth.orientation]))
    return np.array(sensors), np.array(truth)


def test_same_seed_bit_identical() -> None:
    """Two simulators with seed 7 and the same commands produce identical bytes."""
    a, ta = _stream(7)
    b, tb = _stream(7)
    assert a.tobytes() == b.tobytes() and ta.tobytes() == tb.tobytes()


def test_other_seed_other_noise_same_physics() -> None:
    """Seed 8 changes the sensor noise but not the physics (noise never feeds back)."""
    a, ta = _stream(7)
    b, tb = _stream(8)
    assert not np.array_equal(a, b)
    assert ta.tobytes() == tb.tobytes()


def test_reset_reseeds() -> None:
    """reset(seed=...) restarts the noise stream: a reused simulator repeats a fresh one."""
    robot = load_robot('ers210')
    q0 = standing_pose(robot)
    sim = AiboSim(robot, seed=1)
    first = [sim.step(q0).joint_positions for _ in range(20)]
    sim.reset(q0, seed=1)
    again = [sim.step(q0).joint_positions for _ in range(20)]
    assert np.array_equal(np.array(first), np.array(again))
