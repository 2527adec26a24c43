"""One gait on the simulator without ROS: the numbers ``aibo-gait evaluate --json`` prints.

:func:`run_trial` is the whole pipeline of the node graph in one process and one loop, in
lock-step like the accelerated mode: the :class:`~aibo_gait_ros.core.engine.walking.
WalkingEngine` answers each :class:`~aibo_gait_ros.core.sim.aibo_sim.AiboSim` frame with joint
targets; the frame's joint angles (forward kinematics of the hind legs) and paw switches, and
the engine's step phase stamped with the frame's stamp, feed the
:class:`~aibo_gait_ros.core.odometry.estimator.OdometryEstimator`, whose steps, the step phases
and the accelerometer feed one :class:`~aibo_gait_ros.core.fitness.assessor.FitnessAssessor`
per odometry choice. Back-switch edges (the simulator's field protocol) pause and restart the
assessors, as the sensor bridge does through ``fitness_assessor/pause``. The returned
:class:`Trial` keeps every frame's ground truth so that benchmarks and tests can compare.

:func:`evaluate_gait` turns a trial into the fields of ``aibo-gait evaluate --json``
(docs/learning.md). Ground-truth speed is the trunk's displacement over the assessed window
(the last ``seconds − ignore`` seconds; the paper ignores the first 2 s of each 5 s trial)
expressed in the robot's mean heading, divided by the window's duration. ``fitness``,
``error`` and ``speed_odometry`` come from the assessor (``speed_odometry`` is the mean
measured speed of the assessed steps in the chosen odometry, ``speed_odometry_exact`` the
exact variant's over the same steps).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from aibo_gait_ros.core.engine.walking import WalkingEngine, kinematic_top_speed
from aibo_gait_ros.core.fitness.assessor import FitnessAssessor, FitnessResult
from aibo_gait_ros.core.fitness.config import FitnessConfig, fitness_odometry_for
from aibo_gait_ros.core.odometry.config import OdometryConfig
from aibo_gait_ros.core.odometry.estimator import OdometryEstimator
from aibo_gait_ros.core.odometry.feet import HindFeet
from aibo_gait_ros.core.odometry.forearm import Forearms
from aibo_gait_ros.core.odometry.pose import OdomState, turned
from aibo_gait_ros.core.odometry.steps import JointFrame, PhaseSample, StepResult
from aibo_gait_ros.core.requests import as_fast_as_possible
from aibo_gait_ros.core.robot.config import FRAME_DT, LEGS, RobotConfig, load_robot
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.schema import GaitSet

Request = tuple[float, float, float] | Callable[[float], Sequence[float]]


def slippery(robot: RobotConfig, friction: float) -> RobotConfig:
    """The robot on a carpet with sliding friction ``friction`` (the yaml's is 0.9)."""
    f = tuple(robot.contact.friction)
    return dataclasses.replace(robot, contact=dataclasses.replace(
        robot.contact, friction=(float(friction), f[1], f[2])))


@dataclass
class Trial:
    """Everything one simulated run produced, frame by frame (frame 0 is the reset frame)."""

    robot: RobotConfig
    gait: GaitSet
    stamps: np.ndarray              # (N,) s
    truth_pose: np.ndarray          # (N, 3) x, y (m), yaw (rad), world
    truth_position: np.ndarray      # (N, 3) trunk origin, world, m
    acceleration: np.ndarray        # (N, 3) accelerometer, m/s²
    requested: np.ndarray           # (N, 3) as asked
    executed: np.ndarray            # (N, 3) after the engine's limits
    step_index: np.ndarray          # (N,) engine step index answering the frame
    paw_contacts: np.ndarray        # (N, 4) paw switches
    back_switch: np.ndarray         # (N,) bool
    joint_positions: np.ndarray     # (N, 12) measured angles, rad (JOINT_NAMES order)
    alive: np.ndarray               # (N,) bool: frames a bridge would publish
    phases: list[PhaseSample]       # (N,) the engine's step phase answering each frame
    fallen: np.ndarray              # (N,) bool, ground truth
    steps: list[StepResult] = field(default_factory=list)
    odom: list[OdomState] = field(default_factory=list)
    fitness: dict[str, list[FitnessResult]] = field(default_factory=dict)
    contact_fraction: np.ndarray = field(default_factory=lambda: np.zeros(4))
    leg_contact_fraction: np.ndarray = field(default_factory=lambda: np.zeros(4))
    mean_slip: np.ndarray = field(default_factory=lambda: np.zeros(4))
    pauses: list[tuple[float, bool]] = field(default_factory=list)   # (stamp, pressed)
    final_truth: Any = None         # GroundTruth of the last frame

    def frame_at(self, stamp: float) -> int:
        """Index of the frame with this stamp (nearest)."""
        return int(np.clip(round((stamp - self.stamps[0]) / FRAME_DT), 0, len(self.stamps) - 1))


def run_trial(robot: str | RobotConfig, gait: GaitSet, *, seconds: float = 5.0,
              request: Request | None = None, seed: int = 0, noise: bool = True,
              sim_options: Any = None, start: tuple[float, float, float] = (0.0, 0.0, 0.0),
              odometry: OdometryConfig | None = None,
              fitness: FitnessConfig | None = None,
              fitness_odometry: Sequence[str] = ('swing',),
              until_reported: float = 1.0,
              statistics_from: float | None = None,
              pose_jitter: float = 0.0) -> Trial:
    """Walk ``gait`` for ``seconds`` of sim time through engine, sim, estimator and assessors.

    ``request`` is constant or a function of time (s); default "as fast as possible".
    ``sim_options`` a :class:`SimOptions` (default: noise per ``noise``, field protocol on).
    ``fitness_odometry`` names one assessor per odometry choice (core.odometry.
    ODOMETRY_SOURCES), all with ``fitness`` settings otherwise. If an assessor has not reported at ``seconds``, the
    run goes on for at most ``until_reported`` s more (its window needs its last steps).
    ``statistics_from`` (s): the simulator's contact/slip statistics restart then.
    ``pose_jitter`` (rad): the robot starts in the gait's first pose plus a uniform
    perturbation of each joint within ±pose_jitter drawn from ``seed``, so that seeds differ
    in their physics (initial conditions), not only in sensor noise.
    """
    from aibo_gait_ros.core.sim.aibo_sim import AiboSim, SimOptions
    from aibo_gait_ros.core.sim.sensors import NoiseOptions

    cfg = load_robot(robot) if isinstance(robot, str) else robot
    if request is None:
        request = as_fast_as_possible(cfg.name if cfg.name in ('ers7', 'ers210') else 'ers7')
    req_fn: Callable[[float], Sequence[float]] = (
        request if callable(request) else (lambda t, r=tuple(request): r))
    engine = WalkingEngine(cfg, gait)
    engine.set_request(*req_fn(0.0))
    cmd = engine.step()
    opts = sim_options or SimOptions(noise=NoiseOptions(enabled=noise))
    sim = AiboSim(cfg, seed=seed, options=opts)
    pose0 = np.asarray(cmd.joint_targets, dtype=float)
    if pose_jitter > 0:
        pose0 = pose0 + np.random.default_rng([seed, 7]).uniform(-pose_jitter, pose_jitter, 12)
    frame = sim.reset(pose0, x=start[0], y=start[1], yaw=start[2])
    kin = LegKinematics(cfg)
    feet = HindFeet(kin.forward)
    forearms = Forearms(kin)
    est = OdometryEstimator(odometry or OdometryConfig(), forearms)
    base = fitness or FitnessConfig()
    assessors = {k: FitnessAssessor(dataclasses.replace(base, fitness_odometry=k))
                 for k in fitness_odometry}
    rows: dict[str, list] = {k: [] for k in ('stamps', 'pose', 'position', 'acc', 'req', 'exe',
                                             'idx', 'paws', 'switch', 'fallen',
                                             'joints', 'alive', 'phases')}
    trial_steps: list[StepResult] = []
    trial_odom: list[OdomState] = []
    reports: dict[str, list[FitnessResult]] = {k: [] for k in assessors}
    pauses: list[tuple[float, bool]] = []
    pressed = bool(frame.back_switch)
    n = int(round(seconds / FRAME_DT))
    n_max = n + int(round(max(until_reported, 0.0) / FRAME_DT))
    n_stats = None if statistics_from is None else int(round(statistics_from / FRAME_DT))
    i = 0
    while True:
        truth = frame.truth
        rows['stamps'].append(frame.stamp)
        rows['pose'].append(truth.pose.copy())
        rows['position'].append(truth.position.copy())
        rows['acc'].append(np.asarray(frame.acceleration, dtype=float).copy())
        rows['req'].append(np.asarray(cmd.requested, dtype=float))
        rows['exe'].append(np.asarray(cmd.executed, dtype=float))
        rows['idx'].append(cmd.step_index)
        rows['paws'].append(np.asarray(frame.paw_contacts, dtype=bool).copy())
        rows['switch'].append(bool(frame.back_switch))
        rows['fallen'].append(bool(truth.fallen))
        rows['joints'].append(np.asarray(frame.joint_positions, dtype=float).copy())
        rows['alive'].append(bool(frame.alive))
        sample = PhaseSample(frame.stamp, cmd.gait_id, cmd.step_index, cmd.phase,
                             cmd.step_start, cmd.requested, cmd.executed)
        rows['phases'].append(sample)
        if frame.alive:
            if bool(frame.back_switch) != pressed:
                pressed = bool(frame.back_switch)
                pauses.append((frame.stamp, pressed))
                for a in assessors.values():
                    a.pause(pressed, stamp=frame.stamp)     # at the edge frame, as the node does
            left, right = feet.positions(frame.joint_positions)
            paws = frame.paw_contacts
            updates = est.add_frame(JointFrame(frame.stamp, left, right, bool(paws[2]),
                                               bool(paws[3]),
                                               forearms.angles(frame.joint_positions)))
            updates += est.add_phase(sample)
            for k, a in assessors.items():
                reports[k] += a.on_phase(sample)
                reports[k] += a.on_imu(frame.stamp, frame.acceleration)
                for u in updates:
                    reports[k] += a.on_step(u.step)
            for u in updates:
                trial_steps.append(u.step)
                trial_odom.append(u.odom)
        if i >= n and (i >= n_max or all(reports.values())):
            break
        i += 1
        if n_stats is not None and i == n_stats:
            sim.reset_statistics()
        engine.set_request(*req_fn(i * FRAME_DT))
        frame = sim.step(cmd.joint_targets)
        cmd = engine.step()
    return Trial(
        robot=cfg, gait=gait, stamps=np.array(rows['stamps']), truth_pose=np.array(rows['pose']),
        truth_position=np.array(rows['position']), acceleration=np.array(rows['acc']),
        requested=np.array(rows['req']), executed=np.array(rows['exe']),
        step_index=np.array(rows['idx']), paw_contacts=np.array(rows['paws']),
        back_switch=np.array(rows['switch']), fallen=np.array(rows['fallen']),
        joint_positions=np.array(rows['joints']), alive=np.array(rows['alive']),
        phases=rows['phases'],
        steps=trial_steps, odom=trial_odom, fitness=reports,
        contact_fraction=sim.contact_fraction().copy(),
        leg_contact_fraction=sim.leg_contact_fraction().copy(),
        mean_slip=sim.mean_slip().copy(), pauses=pauses, final_truth=frame.truth)


def _twist(x: float, y: float, th: float) -> dict[str, float]:
    return {'x': float(x), 'y': float(y), 'theta': float(th)}


def _twist_or_none(v: np.ndarray | None) -> dict[str, float] | None:
    if v is None or not np.all(np.isfinite(v)):
        return None
    return _twist(*v)


def truth_speed(trial: Trial, i0: int, i1: int) -> np.ndarray:
    """Ground-truth (x, y, θ) speed between frames i0 and i1, in the mean heading's frame."""
    p0, p1 = trial.truth_pose[i0], trial.truth_pose[i1]
    t = max((i1 - i0) * FRAME_DT, FRAME_DT)
    dx, dy = p1[0] - p0[0], p1[1] - p0[1]
    dyaw = turned(trial.truth_pose[i0:i1 + 1, 2])
    heading = p0[2] + 0.5 * dyaw
    c, s = math.cos(heading), math.sin(heading)
    return np.array([(c * dx + s * dy) / t, (-s * dx + c * dy) / t, dyaw / t])


def truth_shaking(trial: Trial, i0: int, i1: int) -> float:
    """Ground-truth body shaking: Σ over world axes of the std of the trunk's acceleration
    (second differences of its position at the frame rate), m/s², frames i0..i1."""
    p = trial.truth_position[max(i0 - 1, 0):i1 + 2]
    if len(p) < 3:
        return math.nan
    acc = np.diff(p, n=2, axis=0) / FRAME_DT ** 2
    return float(np.std(acc, axis=0).sum())


def evaluate_gait(robot_name: str, gait: GaitSet, *, seconds: float = 5.0,
                  request: tuple[float, float, float] | None = None, seed: int = 0,
                  ignore: float = 2.0, noise: bool = True,
                  fitness_odometry: str | None = None, field_protocol: bool = False,
                  pose_jitter: float = 0.03) -> dict[str, Any]:
    """Walk ``gait`` on the simulated ``robot_name`` and return the evaluation fields.

    ``request`` defaults to "as fast as possible" (docs/design.md: 0.6 m/s ERS-7, 0.45 m/s
    ERS-210). The robot starts standing in the engine's first-frame pose. The fitness uses
    a window of ``ignore`` s transition and ``seconds − ignore`` s assessment and the
    ``fitness_odometry`` choice (default: the robot's, ``fitness_odometry_for``). The robot walks on an endless carpet unless
    ``field_protocol`` (then the 4.2 m field's pick-up-and-turn interrupts long runs).
    ``seed`` draws the sensor noise and a start-pose perturbation of ±``pose_jitter`` rad per
    joint (default 0.03 rad ≈ 1.7°, the robot set down by hand), so fresh seeds are fresh trials.
    """
    from aibo_gait_ros.core.sim import FieldOptions, NoiseOptions, SimOptions
    if request is None:
        request = as_fast_as_possible(robot_name)
    odometry = fitness_odometry or fitness_odometry_for(robot_name)
    ignore = min(ignore, seconds)
    cfg = FitnessConfig(transition=ignore, assess=max(seconds - ignore, FRAME_DT))
    sim_options = SimOptions(noise=NoiseOptions(enabled=noise),
                             field=FieldOptions(enabled=field_protocol))
    trial = run_trial(robot_name, gait, seconds=seconds, request=request, seed=seed,
                      noise=noise, sim_options=sim_options, fitness=cfg,
                      fitness_odometry=(odometry,),
                      pose_jitter=pose_jitter,
                      statistics_from=(round(ignore / FRAME_DT) + 1) * FRAME_DT)
    n = int(round(seconds / FRAME_DT))
    n_ignore = int(round(ignore / FRAME_DT))
    i0, i1 = n_ignore, n     # ground truth from frame i0 to frame i1 (frame 0: reset)
    window = slice(i0 + 1, i1 + 1)
    a = trial.acceleration[window]
    vib = float(np.std(a[:, 0]) + np.std(a[:, 1]) + np.std(a[:, 2])) if len(a) else math.nan
    report = trial.fitness[odometry][0] if trial.fitness[odometry] else None
    speed_odo = speed_exact = None
    if report is not None and report.steps_assessed > 0:
        speed_odo = report.measured_mean
        inside = [s.measured_exact for s in trial.steps
                  if s.start >= report.window_start - 1e-6 and s.end <= report.window_end + 1e-6
                  and np.all(np.isfinite(s.measured_exact))]
        speed_exact = np.mean(inside, axis=0) if inside else None
    out: dict[str, Any] = {
        'robot': robot_name,
        'gait_id': gait.gait_id,
        'seconds': seconds,
        'seed': seed,
        'fitness': None if report is None or not report.valid else report.fitness,
        'fitness_status': None if report is None else report.status,
        'error': None if report is None or not math.isfinite(report.error) else report.error,
        'fitness_odometry': odometry,
        'steps_assessed': 0 if report is None else report.steps_assessed,
        'vibration': report.vibration if report is not None and math.isfinite(
            report.vibration) else vib,
        'fell': bool(trial.fallen[:i1 + 1].any()),
        'steps': len(set(trial.step_index[window].tolist())),
        'speed_ground_truth': _twist(*truth_speed(trial, i0, i1)),
        'speed_odometry': _twist_or_none(speed_odo),
        'speed_odometry_exact': _twist_or_none(speed_exact),
        'requested': _twist(*request),
        'executed': _twist(*trial.executed[window].mean(axis=0)),
        'kinematic_top_speed': kinematic_top_speed(gait),
        'paw_contact_fraction': dict(zip(LEGS, map(float, trial.contact_fraction))),
        'paw_switch_fraction': dict(zip(LEGS, map(float, trial.paw_contacts[window].mean(
            axis=0)))),
        'leg_contact_fraction': dict(zip(LEGS, map(float, trial.leg_contact_fraction))),
        'paw_slip': dict(zip(LEGS, map(float, trial.mean_slip))),
        'body_height': float(trial.final_truth.body_height),
        'pitch': float(trial.final_truth.pitch),
        'shaking_ground_truth': truth_shaking(trial, i0 + 1, i1),
    }
    return out
