"""Joint commands from outside: checked names, values and limits, one frame or a batch."""
from __future__ import annotations

import numpy as np
import pytest

from aibo_gait_ros.core.robot.config import JOINT_NAMES, load_robot
from aibo_gait_ros.core.robot.joints import (LIMIT_TOLERANCE, JointCommandError,
                                             validate_command, validate_commands)

ROBOT = load_robot('ers7')
MID = 0.5 * (ROBOT.joint_lower + ROBOT.joint_upper)


def test_a_batch_is_checked_as_its_frames_one_by_one():
    """validate_commands over (n, 12) rows gives what validate_command gives each row,
    clipping a target within LIMIT_TOLERANCE of a limit onto it."""
    rows = np.stack([MID, MID + 0.01, ROBOT.joint_upper + 0.5 * LIMIT_TOLERANCE])
    got = validate_commands(rows, ROBOT)
    want = np.stack([validate_command(JOINT_NAMES, r, ROBOT) for r in rows])
    np.testing.assert_array_equal(got, want)
    assert (got[2] == ROBOT.joint_upper).all()


@pytest.mark.parametrize('value, reason', [
    (np.nan, "frame 1: joint 'rf_abductor' is not finite"),
    (9.0, "frame 1: joint 'rf_abductor' target 9 rad is outside its limits"),
])
def test_a_bad_frame_names_its_frame_and_joint(value, reason):
    rows = np.stack([MID, MID, MID])
    rows[1, JOINT_NAMES.index('rf_abductor')] = value
    rows[2, 0] = value                                   # the first bad one is named
    with pytest.raises(JointCommandError, match=reason.replace('(', r'\(')):
        validate_commands(rows, ROBOT)
    with pytest.raises(JointCommandError, match='want'):
        validate_commands(rows[:, :11], ROBOT)
