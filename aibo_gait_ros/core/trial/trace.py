"""A gait walked on the simulator, traced frame by frame for the report's plots.

Records, per 8 ms frame: each leg's paw and knee position in the body frame as commanded
(forward kinematics of the engine's joint targets) and as measured (of the measured joint
angles), the legs' true ground contact, the ground-truth pose, and the proprioceptive
odometry pose (core.odometry, exact variant) with the forward-odometry baseline.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aibo_gait_ros.core.engine.walking import WalkingEngine
from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.feet import HindFeet
from aibo_gait_ros.core.odometry.steps import JointFrame, PhaseSample
from aibo_gait_ros.core.robot.config import FRAME_DT, LEGS, load_robot
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.schema import GaitSet


@dataclass
class Trace:
    t: np.ndarray                # (T,) s
    paw_cmd: np.ndarray          # (T, 4, 3) m, body frame
    paw_meas: np.ndarray
    knee_cmd: np.ndarray
    knee_meas: np.ndarray
    contact: np.ndarray          # (T, 4) bool, any part of the lower leg on the floor (truth)
    truth_pose: np.ndarray       # (T, 3)
    odom_pose: np.ndarray        # (K, 3) after each step
    forward_pose: np.ndarray     # (K, 3)
    odom_t: np.ndarray           # (K,)


def trace_gait(robot_name: str, gait: GaitSet, *, seconds: float = 6.0,
               request: tuple[float, float, float] = (0.6, 0.0, 0.0), seed: int = 0) -> Trace:
    from aibo_gait_ros.core.sim import AiboSim, FieldOptions, SimOptions
    robot = load_robot(robot_name)
    kin = LegKinematics(robot)
    engine = WalkingEngine(robot, gait, kinematics=kin)
    engine.set_request(*request)
    out = engine.step()
    # an endless carpet: the field protocol's pick-up would put the robot in the air
    sim = AiboSim(robot, seed=seed, options=SimOptions(field=FieldOptions(enabled=False)))
    frame = sim.reset(out.joint_targets)
    feet = HindFeet(kin.forward)
    odo = OdometryEstimator(OdometryConfig(odom_source='exact'))   # the hind feet alone
    n = int(round(seconds / FRAME_DT))
    rec = {k: [] for k in ('t', 'pc', 'pm', 'kc', 'km', 'c', 'gt')}
    odom, fwd, odom_t = [], [], []
    pose0 = frame.truth.pose.copy()
    for _ in range(n):
        frame = sim.step(out.joint_targets)
        stamp = frame.stamp
        q_cmd, q_meas = out.joint_targets, frame.joint_positions
        rec['t'].append(stamp)
        rec['pc'].append([kin.forward(leg, q_cmd[3 * i:3 * i + 3]) for i, leg in enumerate(LEGS)])
        rec['pm'].append([kin.forward(leg, q_meas[3 * i:3 * i + 3]) for i, leg in enumerate(LEGS)])
        rec['kc'].append([kin.knee(leg, q_cmd[3 * i:3 * i + 3]) for i, leg in enumerate(LEGS)])
        rec['km'].append([kin.knee(leg, q_meas[3 * i:3 * i + 3]) for i, leg in enumerate(LEGS)])
        rec['c'].append(np.asarray(frame.truth.leg_contact, dtype=bool))
        rec['gt'].append(frame.truth.pose - pose0)
        left, right = feet.positions(q_meas)
        updates = odo.add_phase(PhaseSample(stamp, out.gait_id, out.step_index, out.phase,
                                            out.step_start, np.asarray(out.requested),
                                            np.asarray(out.executed)))
        updates += odo.add_frame(JointFrame(stamp, left, right, bool(frame.paw_contacts[2]),
                                            bool(frame.paw_contacts[3])))
        for u in updates:
            odom.append(u.odom.pose.copy())
            fwd.append(u.odom.forward_pose.copy())
            odom_t.append(u.odom.stamp)
        out = engine.step()
    sim.close()
    a = {k: np.asarray(v) for k, v in rec.items()}
    return Trace(a['t'], a['pc'], a['pm'], a['kc'], a['km'], a['c'], a['gt'],
                 np.asarray(odom).reshape(-1, 3), np.asarray(fwd).reshape(-1, 3),
                 np.asarray(odom_t))
