"""AiboSim walking: a scripted open-loop trot moves the robot in ground truth."""
from __future__ import annotations

import numpy as np
import pytest

from aibo_gait_ros.core.robot.config import ROBOT_NAMES, load_robot
from aibo_gait_ros.core.sim import AiboSim, standing_pose
from simtools import trot


def walk(name: str, amp: float, seconds: float = 4.0) -> tuple[AiboSim, np.ndarray]:
    robot = load_robot(name)
    sim = AiboSim(robot, seed=0)
    q0 = standing_pose(robot)
    f = sim.reset(q0)
    assert f.truth is not None
    start = f.truth.pose.copy()
    path = []
    for k in range(int(seconds / 0.008)):
        f = sim.step(trot(q0, (k + 1) * 0.008, amp))
        assert f.truth is not None and not f.truth.fallen
        path.append(f.truth.pose - start)
    return sim, np.array(path)


def _forward_distance(path: np.ndarray) -> float:
    """Distance travelled along the robot's changing heading (sum of per-frame steps)."""
    d = np.diff(path, axis=0)
    yaw = path[1:, 2]
    return float(np.sum(d[:, 0] * np.cos(yaw) + d[:, 1] * np.sin(yaw)))


@pytest.mark.parametrize('name', ROBOT_NAMES)
def test_trot_forward_and_backward(name: str) -> None:
    """The forward trot moves the body forward (> 0.2 m in 4 s), the reversed trot backward
    (< -0.03 m): the direction follows the scripted stance stroke (ground truth). The
    open-loop trot is no gait: with the Webots mass split of the ERS-7 (heavier legs) the
    reversed one covers only -0.06 m (ERS-210 -0.35 m), the forward one about 1 m."""
    _, fwd = walk(name, 0.25)
    _, back = walk(name, -0.25)
    assert _forward_distance(fwd) > 0.2
    assert _forward_distance(back) < -0.03


def test_trot_contact_statistics() -> None:
    """While trotting every paw is on the ground part of the time (0.2 < fraction < 0.8) and
    slips with a positive mean speed; the exposed fractions equal the per-frame truth."""
    sim, _ = walk('ers7', 0.25, seconds=2.0)
    frac = sim.contact_fraction()
    assert np.all(frac > 0.2) and np.all(frac < 0.8)
    assert np.all(sim.mean_slip() > 0.0)
    assert np.all(sim.leg_contact_fraction() >= frac)
