"""The odometry estimator: proprioceptive odometry from the hind feet (issue 5, DESIGN.md §2–§3)."""
from __future__ import annotations

import json
import re
import sys
import time
from functools import partial

from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import JointState

from aibo_gait_ros.conversions import (FOOT_CONTACTS_FIELDS, JOINT_STATE_FIELDS,
                                       STEP_PHASE_FIELDS, InputMessageError,
                                       foot_contacts_to_bools, joint_state_to_angles,
                                       odom_state_to_msg, stamp_to_float,
                                       step_phase_to_sample, step_result_to_msg)
from aibo_gait_ros.core.errors import AiboGaitError, OdometryError
from aibo_gait_ros.core.forearm_odometry import Forearms
from aibo_gait_ros.core.kinematics import LegKinematics
from aibo_gait_ros.core.odometry import (HindFeet, OdometryConfig, OdometryEstimator,
                                         StepUpdate)
from aibo_gait_ros.core.odometry_calibration import load_calibration, step_record
from aibo_gait_ros.core.robot import LEGS, load_robot
from aibo_gait_ros.msg import FootContacts, StepOdometry, StepPhase
from aibo_gait_ros.nodes._common import (declare_gate_timeout, declare_readers, reliable_qos,
                                         run_node,
                                         subscribe_fields, subscribe_when_connected)

_SEGMENTATION = {'step_phase': 'phase', 'contacts': 'contact'}


class OdometryEstimatorNode(Node):
    """Measures each complete step from joint angles and paw switches; integrates ``odom``.

    The node converts messages and calls :class:`~aibo_gait_ros.core.odometry.OdometryEstimator`
    (the paper's eqs. 1, 6–8, 12 and the exact variant). Stamps are the messages'
    ``header.stamp`` (sim time in accelerated mode), so it works with ``use_sim_time``; the
    node clock is not used for any computation.

    Parameters:
        executor (str, 'single_threaded'): ``events`` spins the node on rclpy's
            EventsExecutor (nodes/_common.py; the learn graph's choice).
        robot (str, 'ers7'): robot model (``config/robots/<robot>.yaml``) for the forward
            kinematics: ``ers7`` or ``ers210``.
        legs (str[2], ['lh', 'rh']): the (left, right) legs whose joint angles and paw
            switches measure the motion (the PWalk gait walks on the front knees, so only
            the hind paw switches close).
        segmentation (str, 'step_phase'): step boundaries from ``step_phase.step_start``
            (``step_phase``) or from touchdowns of one foot (``contacts``, for an engine that
            publishes no step phase).
        reference_foot (str, 'left'): ``contacts`` mode: whose touchdowns delimit steps.
        debounce_frames (int, 2): paw-switch runs shorter than this many frames are chatter.
        max_contact_switches (int, 16): more changes per foot and step → ``contact_chatter``
            (a scraping swing paw gives 8–10 on the simulated carpet).
        min_stance_frames (int, 6), stance_trim_frames (int, 1): the exact variant counts
            only contact runs this long, less this many frames at each end, as stance.
        stance_velocity (str, 'slope'): the exact variant's stance-foot velocity: the
            least-squares slope over the stance frames, or ``displacement`` over contact time.
        min_contact_fraction (float, 0.05): a foot on the ground less than this → ``low_contact``.
        max_gap_frames (float, 1.5): a gap between frames longer than this marks ``frame_gap``.
        radius (float, 0.0): r of eqs. (6)–(8), m; 0: the hind feet's mean lateral distance.
        odom_source (str, 'exact'): the speeds that move ``odom``: exact, swing, paper, or
            swing_forearm / exact_forearm (x, y averaged with ``measured_forearm``), or rigid
            (``measured_rigid``: the rigid fit over the hind paws and the forearm contacts;
            with a calibration that has cross terms, the best on the simulated ERS-7, see
            docs/NOTES-odometry-fitness.md).
        forearm (bool, true): also measure the body's speed from the front legs' angles
            (``StepOdometry.measured_forearm``, core/forearm_odometry.py; needs ``legs`` lh, rh,
            whose switches gate the diagonal forearms). A frame without the front joints' angles
            still counts for the hind feet; its step's ``measured_forearm`` is NaN.
        invalid_policy (str, 'forward'): an invalid step moves ``odom`` by the executed
            request (``forward``, with 10× the noise) or not at all (``hold``).
        scale (float[3], [1, 1, 1]): calibration gains on ``odom``'s (x, y, θ) twist.
        cross (float[3], [0, 0, 0]): calibration cross terms on the same twist: x += c₀·y,
            y += c₁·x, θ += c₂·y (a gait that crabs, or turns while walking sideways).
        rigid_trim (float, 0.2): ``measured_rigid`` averages each contact's per-frame
            velocities without this fraction at both ends.
        heading_source (str, 'measured'): ``odom``'s turn rate from the hind feet
            (``measured``), from the executed request (``executed``), or the executed one
            corrected by the feet's low-passed disagreement (``blend``; core OdometryConfig).
        calibration_file (str, ''): a calibration YAML (``aibo-gait calibrate-odometry``, or
            written by hand); when set, its odom_source, heading_source, gains (also of the
            executed turn rate), cross terms, slip table and step noise replace the parameters
            above and the twist covariance.
        odom_rate (float, 0.0): Hz (message time) at which ``odom`` is published; 0: every
            ``joint_states`` frame. Between steps the pose is dead-reckoned with the last
            step's twist; each step's measurement replaces that prediction.
        frame_id (str, 'odom'), child_frame_id (str, 'base_link'): REP-105 frames of ``odom``.
        step_log (str, ''): a file to which every published step is appended as one JSON line
            (core.odometry_calibration.step_record), flushed per step: a real robot's
            calibration walks for ``aibo-gait calibrate-odometry --walks``. '': none.
        queue_depth (int, 1000): depth of the reliable input subscriptions (8 s of 8 ms frames).
        wait_for_readers (str[], ['']): node names; if given, subscribe to ``step_phase`` only
            once they read ``step_odometry`` (matched) and a ``joint_states`` and a ``foot_contacts``
            message have arrived (the learn graph's start-up gate, ``_common.StartGate``: the
            engine answers no frame until its step_phase writer has matched this node).
        gate_timeout (float, 0.0): s on the steady clock; a start-up gate still shut then ends
            the process with exit code 3 and a one-line reason, so that a supervisor starts it
            anew (``_common.StartGate``: Fast DDS shared memory may never deliver to a process
            restarted after a kill -9). 0: wait forever.

    Subscribes:
        joint_states (sensor_msgs/JointState): measured angles, rad, names ``<leg>_<joint>``.
        foot_contacts (aibo_gait_ros/FootContacts): paw switches by name (lf rf lh rh).
        step_phase (aibo_gait_ros/StepPhase): the engine's step clock and request.

    Publishes:
        step_odometry (aibo_gait_ros/StepOdometry): one per complete step, header.stamp = the
            step's end; ``valid``/``reason`` say whether it could be measured.
        odom (nav_msgs/Odometry): pose in ``odom``, twist in ``base_link``, 6×6 covariances
            (z, roll, pitch 1e6: planar).

    Bad input (unequal name/position lengths, missing joints or paws, NaN) is logged with the
    reason (at most once a second per kind of problem) and the frame skipped; its step then closes as
    ``frame_gap``.
    """

    def __init__(self, **kw) -> None:
        super().__init__('odometry_estimator', **kw)
        p = self.declare_parameter
        robot = load_robot(p('robot', 'ers7').value)
        legs = tuple(p('legs', ['lh', 'rh']).value)
        if len(legs) != 2 or any(leg not in LEGS for leg in legs):
            raise OdometryError(f'legs must be two of {LEGS}, got {list(legs)}')
        segmentation = p('segmentation', 'step_phase').value
        if segmentation not in _SEGMENTATION:
            raise OdometryError(f'segmentation must be one of {tuple(_SEGMENTATION)}, '
                                f'got {segmentation!r}')
        radius = float(p('radius', 0.0).value)
        d = OdometryConfig()     # the core's defaults are the parameters' defaults
        self._config = OdometryConfig(
            segmentation=_SEGMENTATION[segmentation],
            reference_foot=p('reference_foot', d.reference_foot).value,
            debounce_frames=int(p('debounce_frames', d.debounce_frames).value),
            max_contact_switches=int(p('max_contact_switches', d.max_contact_switches).value),
            min_contact_fraction=float(p('min_contact_fraction', d.min_contact_fraction).value),
            min_stance_frames=int(p('min_stance_frames', d.min_stance_frames).value),
            stance_trim_frames=int(p('stance_trim_frames', d.stance_trim_frames).value),
            stance_velocity=p('stance_velocity', d.stance_velocity).value,
            max_gap_frames=float(p('max_gap_frames', d.max_gap_frames).value),
            radius=radius if radius > 0 else None,
            odom_source=p('odom_source', d.odom_source).value,
            invalid_policy=p('invalid_policy', d.invalid_policy).value,
            scale=tuple(float(v) for v in p('scale', list(d.scale)).value),
            cross=tuple(float(v) for v in p('cross', list(d.cross)).value),
            rigid_trim=float(p('rigid_trim', d.rigid_trim).value),
            heading_source=p('heading_source', d.heading_source).value)
        calibration = p('calibration_file', '').value
        if calibration:
            cal = load_calibration(calibration)
            self._config = cal.apply(self._config)
            self.get_logger().info(
                f'calibration {calibration}: {cal.gait} on {cal.robot or "?"}, gains '
                f'{", ".join(f"{v:.3f}" for v in cal.scale)}, cross '
                f'{", ".join(f"{v:.3f}" for v in cal.cross)}, {len(cal.slip_table)} slip-table '
                f'entries, odom from {cal.odom_source}, heading {cal.heading_source}')
        self._odom_rate = float(p('odom_rate', 0.0).value)
        if self._odom_rate < 0:
            raise OdometryError(f'odom_rate must be >= 0 Hz, got {self._odom_rate}')
        self._frame_id = p('frame_id', 'odom').value
        self._child_frame_id = p('child_frame_id', 'base_link').value
        depth = int(p('queue_depth', 1000).value)
        self._legs = legs
        kin = LegKinematics(robot)
        self._feet = HindFeet(kin.forward, legs)
        self._forearms = Forearms(kin) if p('forearm', True).value else None
        if self._forearms is not None and legs != ('lh', 'rh'):
            raise OdometryError(f'forearm odometry is gated by the hind switches: legs must be '
                                f'[lh, rh] (got {list(legs)}), or set forearm false')
        names = self._feet.joint_names
        self._names = names + (self._forearms.joint_names if self._forearms else ())
        self._estimator = OdometryEstimator(self._config, self._forearms)
        log = p('step_log', '').value
        self._step_log = None
        if log:                 # opened once every other parameter has been checked
            try:
                self._step_log = open(log, 'a', buffering=1)      # line-buffered
            except OSError as exc:
                raise OdometryError(f'step_log {log}: {exc.strerror or exc}') from None
        self._last_odom = -float('inf')
        self._late = 0
        self._warned: dict[str, float] = {}
        self.skipped_frames = 0
        qos = reliable_qos(depth)
        self._pub_step = self.create_publisher(StepOdometry, 'step_odometry', qos)
        self._pub_odom = self.create_publisher(Odometry, 'odom', 10)
        self._delivered = {'joint_states': False, 'foot_contacts': False}
        subscribe_fields(self, JointState, 'joint_states', self._on_joints, qos,
                         JOINT_STATE_FIELDS)
        subscribe_fields(self, FootContacts, 'foot_contacts', self._on_contacts, qos,
                         FOOT_CONTACTS_FIELDS)
        subscribe_when_connected(
            self, StepPhase, 'step_phase', self._on_phase, qos, writer=self._pub_step,
            readers=declare_readers(self), give_up_after=declare_gate_timeout(self),
            delivered={f'a {topic} message': partial(self._delivered.get, topic)
                       for topic in self._delivered}, fields=STEP_PHASE_FIELDS)
        self.get_logger().info(
            f'odometry on {robot.name} legs {"/".join(legs)}, segmentation {segmentation}, '
            f'odom from {self._config.odom_source}, forearms {"on" if self._forearms else "off"}')

    # -- callbacks -----------------------------------------------------------------------------

    def _on_joints(self, msg: JointState) -> None:
        self._delivered['joint_states'] = True
        stamp = stamp_to_float(msg.header.stamp)
        front = None
        try:
            try:
                angles = joint_state_to_angles(msg, self._names)
                if self._forearms is not None:
                    front = self._forearms.angles(angles)
            except InputMessageError as exc:
                angles = joint_state_to_angles(msg, self._feet.joint_names)
                if self._forearms is not None:    # the hind feet alone still measure
                    self._warn('front' + re.sub(r'[0-9.]+', '#', str(exc)),
                               f'measured_forearm NaN at t={stamp:.3f}: {exc}')
            left, right = self._feet.positions(angles)
        except (InputMessageError, AiboGaitError) as exc:
            self._skip('joint_states', stamp, exc)
            return
        self._publish(self._estimator.add_positions(stamp, left, right, front))
        self._maybe_odom(stamp)

    def _on_contacts(self, msg: FootContacts) -> None:
        self._delivered['foot_contacts'] = True
        stamp = stamp_to_float(msg.header.stamp)
        try:
            cl, cr = foot_contacts_to_bools(msg, self._legs)
        except InputMessageError as exc:
            self._skip('foot_contacts', stamp, exc)
            return
        self._publish(self._estimator.add_contacts(stamp, cl, cr))

    def _on_phase(self, msg: StepPhase) -> None:
        self._publish(self._estimator.add_phase(step_phase_to_sample(msg)))

    # -- outputs -------------------------------------------------------------------------------

    def _publish(self, updates: list[StepUpdate]) -> None:
        for u in updates:
            self._pub_step.publish(step_result_to_msg(u.step))
            if self._step_log is not None:
                self._step_log.write(json.dumps(step_record(u.step)) + '\n')
            if not u.step.valid:
                self.get_logger().debug(f'step {u.step.step_index} invalid: {u.step.reason}')
        late = self._estimator.late_frames
        if late > self._late:
            self._warn('late', f'{late - self._late} frame(s) arrived after their step was '
                               f'closed (dropped; {late} so far)')
            self._late = late

    def destroy_node(self) -> None:
        if self._step_log is not None:
            self._step_log.close()
            self._step_log = None
        super().destroy_node()

    def _maybe_odom(self, stamp: float) -> None:
        if self._odom_rate > 0 and stamp - self._last_odom < 1.0 / self._odom_rate - 1e-6:
            return
        self._last_odom = stamp
        self._pub_odom.publish(odom_state_to_msg(self._estimator.state, stamp=stamp,
                                                 frame_id=self._frame_id,
                                                 child_frame_id=self._child_frame_id))

    def _skip(self, topic: str, stamp: float, exc: Exception) -> None:
        self.skipped_frames += 1
        # one warning a second per kind of problem (numbers stripped from the reason)
        self._warn(topic + re.sub(r'[0-9.]+', '#', str(exc)),
                   f'skipped the frame at t={stamp:.3f}: {exc}')

    def _warn(self, kind: str, text: str) -> None:
        now = time.monotonic()
        if now - self._warned.get(kind, -10.0) >= 1.0:
            self._warned[kind] = now
            self.get_logger().warning(text)


def main(args=None) -> int:
    return run_node(OdometryEstimatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
