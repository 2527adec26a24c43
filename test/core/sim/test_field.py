"""AiboSim field protocol: pick up, turn and set down at the end of the 4.2 m field."""
from __future__ import annotations

import math

import numpy as np

from aibo_gait_ros.core.robot.config import load_robot
from aibo_gait_ros.core.sim import AiboSim, FieldOptions, SimOptions, standing_pose
from simtools import trot


def _angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def test_field_protocol_fires_at_field_end() -> None:
    """Started 0.5 m from the +x end and trotting towards it: the back switch is pressed,
    the robot is lifted and turned by ~180° (±0.35 rad), set down on its paws, and the switch
    released; afterwards it walks back into the field (x decreasing)."""
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=0)
    q0 = standing_pose(robot)
    sim.reset(q0, x=1.6)
    events = []
    max_height = 0.0
    pressed = False
    for k in range(int(6.0 / 0.008)):
        f = sim.step(trot(q0, (k + 1) * 0.008, 0.25))
        assert f.truth is not None
        if f.back_switch != pressed:
            pressed = f.back_switch
            events.append((f.stamp, pressed, f.truth.pose.copy()))
        if pressed:
            max_height = max(max_height, f.truth.body_height)
    assert [e[1] for e in events][:2] == [True, False]
    (t_on, _, p_on), (t_off, _, p_off) = events[0], events[1]
    assert p_on[0] > 4.2 / 2 - 0.3 - 0.01            # fired within the 0.3 m margin
    o = FieldOptions()
    assert t_off - t_on >= o.press_time + o.lift_time + o.turn_time + o.lower_time - 0.02
    assert abs(abs(_angle(p_off[2] - p_on[2])) - math.pi) < 0.35
    assert max_height > 0.117 + 0.08                   # lifted by ~lift_height (0.1 m)
    assert f.truth.body_height < 0.13 and not f.truth.fallen and sim.field.turns == 1
    assert f.truth.pose[0] < p_off[0]


def test_field_protocol_can_be_disabled() -> None:
    """With the protocol disabled the robot walks past the margin without a press."""
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=0, options=SimOptions(field=FieldOptions(enabled=False)))
    q0 = standing_pose(robot)
    sim.reset(q0, x=1.7)
    for k in range(int(1.5 / 0.008)):
        f = sim.step(trot(q0, (k + 1) * 0.008, 0.25))
        assert not f.back_switch
    assert f.truth is not None and f.truth.pose[0] > 1.8


def test_no_press_in_the_middle() -> None:
    """Standing in the middle of the field never presses the back switch."""
    robot = load_robot('ers210')
    sim = AiboSim(robot, seed=0)
    q0 = standing_pose(robot)
    sim.reset(q0)
    assert not any(sim.step(q0).back_switch for _ in range(200))
    assert np.isfinite(sim.data.qpos).all()
