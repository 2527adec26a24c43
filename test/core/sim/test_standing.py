"""AiboSim standing: the default pose is held for 10 s without sag or contact chatter."""
from __future__ import annotations

import numpy as np
import pytest

from aibo_gait_ros.core.errors import BackendError
from aibo_gait_ros.core.robot.config import ROBOT_NAMES, load_robot
from aibo_gait_ros.core.sim import AiboSim, standing_pose


@pytest.mark.parametrize('name', ROBOT_NAMES)
def test_standing_pose_held_for_10s(name: str) -> None:
    """10 s standing: body height within 3 mm, paw switches never change, all four paws down,
    accelerometer mean ≈ gravity (0, 0, +9.81) within 0.2 m/s² (physics: at rest)."""
    robot = load_robot(name)
    sim = AiboSim(robot, seed=3)
    q = standing_pose(robot)
    first = sim.reset(q)
    heights, switches, acc = [], [], []
    for _ in range(1250):
        f = sim.step(q)
        assert f.truth is not None
        heights.append(f.truth.body_height)
        switches.append(f.paw_contacts)
        acc.append(f.acceleration)
    h = np.array(heights)
    assert h.max() - h.min() < 0.003
    assert np.all(np.array(switches) == first.paw_contacts)
    assert first.paw_contacts.all()
    np.testing.assert_allclose(np.mean(acc, axis=0), [0, 0, 9.81], atol=0.2)
    assert not f.truth.fallen and f.alive and not f.back_switch


def test_reset_in_given_pose_stands_on_floor() -> None:
    """reset(pose) drops the robot from just above the floor: after settling the lowest paw
    touches (contact on) and the trunk height matches the pose's leg length within 5 mm.
    115 mm, not the default 105: at 90-100 mm the front knee bends so far that the forearm's
    paw end lies level with the paw and (plastic, friction 0.4) carries the front instead."""
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=0)
    q = standing_pose(robot, height=0.115)
    f = sim.reset(q)
    assert f.truth is not None and f.truth.paw_contact.all()
    # paw centre 115 mm below the hips plus the 13 mm paw radius (hand computation)
    assert f.truth.body_height == pytest.approx(0.115 + robot.paw_radius, abs=0.005)
    assert f.stamp == 0.0


def test_bad_commands_rejected_and_clipped() -> None:
    """Non-finite or wrongly shaped commands raise; out-of-range targets are clipped."""
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=0)
    with pytest.raises(BackendError):
        sim.step(np.full(12, np.nan))
    with pytest.raises(BackendError):
        sim.step(np.zeros(11))
    sim.step(np.full(12, 10.0))
    np.testing.assert_allclose(sim.data.ctrl, robot.joint_upper)


def test_frames_are_8ms() -> None:
    """Stamps advance by exactly 8 ms per step."""
    sim = AiboSim(load_robot('ers7'), seed=0)
    q = standing_pose(sim.robot)
    stamps = [sim.step(q).stamp for _ in range(5)]
    assert stamps == [0.008, 0.016, 0.024, 0.032, 0.04]
