"""Tests of aibo_gait_ros.core.robot.kinematics: forward/inverse kinematics and the front cowling."""
from __future__ import annotations

import math

import numpy as np
import pytest

from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.robot.config import LEGS, ROBOT_NAMES, load_robot

# Tekkotsu project/ms/config/ERS-7.kin leg chains: (theta deg, d mm, alpha deg, r mm) per link;
# each joint's angle rotates about the z axis of the frame its link entry defines.
TEKKOTSU = {
    'lf': [(0, 0, 90, 65), (-90, -62.5, -90, 0), (0, 9, 90, 69.5), (-4.4088, -4.7, 0, 65.434)],
    'rf': [(0, 0, 90, 65), (-90, 62.5, 90, 0), (0, -9, -90, 69.5), (-4.4088, 4.7, 0, 65.434)],
    'lh': [(0, 0, -90, -65), (90, 62.5, 90, 0), (0, -9, -90, 69.5),
           (-11.537, 4.7, 180, 67.647)],
    'rh': [(0, 0, -90, -65), (90, -62.5, -90, 0), (0, 9, 90, 69.5),
           (-11.537, -4.7, 180, 67.647)],
}


def _dh(theta: float, d: float, alpha: float, r: float) -> np.ndarray:
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, r * ct], [st, ct * ca, -ct * sa, r * st],
                     [0, sa, ca, d], [0, 0, 0, 1]])


def _tekkotsu_paw(leg: str, q: np.ndarray) -> np.ndarray:
    t = np.eye(4)
    for i, (th, d, al, r) in enumerate(TEKKOTSU[leg]):
        t = t @ _dh(math.radians(th), d, math.radians(al), r)
        if i < 3:
            t = t @ _dh(q[i], 0, 0, 0)
    return t[:3, 3] / 1000.0


@pytest.fixture(scope='module', params=ROBOT_NAMES)
def kin(request: pytest.FixtureRequest) -> LegKinematics:
    return LegKinematics(load_robot(request.param))


@pytest.mark.parametrize('leg', LEGS)
def test_forward_matches_tekkotsu_chain(kin: LegKinematics, leg: str) -> None:
    """forward() equals Tekkotsu's DH chain (ERS-7.kin) for random angles within 1 µm."""
    rng = np.random.default_rng(1)
    lo, hi = kin.limits(leg)
    for _ in range(100):
        q = rng.uniform(lo, hi)
        np.testing.assert_allclose(kin.forward(leg, q), _tekkotsu_paw(leg, q), atol=1e-6)


def test_zero_pose(kin: LegKinematics) -> None:
    """Zero pose: front paw 65+9-5.03 = 68.97 mm forward, 69.5+65.24 = 134.74 mm down (hand)."""
    p = kin.forward('lf', np.zeros(3))
    np.testing.assert_allclose(p * 1000, [68.97, 67.2, -134.74], atol=0.01)
    p = kin.forward('rh', np.zeros(3))
    np.testing.assert_allclose(p * 1000, [-60.47, -67.2, -135.78], atol=0.01)


def test_sign_conventions(kin: LegKinematics) -> None:
    """Rotator and knee + move the paw towards the leg's own end; abductor + moves it outward."""
    z = np.zeros(3)
    for leg in LEGS:
        sx = 1.0 if leg[1] == 'f' else -1.0
        sy = 1.0 if leg[0] == 'l' else -1.0
        p0 = kin.forward(leg, z)
        assert sx * (kin.forward(leg, [0.3, 0, 0])[0] - p0[0]) > 0.03
        assert sy * (kin.forward(leg, [0, 0.3, 0])[1] - p0[1]) > 0.03
        assert sx * (kin.forward(leg, [0, 0, 0.3])[0] - p0[0]) > 0.015


def test_knee_position(kin: LegKinematics) -> None:
    """The knee is sqrt(69.5² + 9²) = 70.08 mm from the hip point for any angles (hand)."""
    rng = np.random.default_rng(2)
    for leg in LEGS:
        q = rng.uniform(*kin.limits(leg))
        d = kin.knee(leg, q) - kin.robot.hip_position(leg)
        assert np.linalg.norm(d) == pytest.approx(math.hypot(0.0695, 0.009), abs=1e-9)


@pytest.mark.parametrize('leg', LEGS)
def test_round_trip_workspace(kin: LegKinematics, leg: str) -> None:
    """IK(FK(q)) reproduces every reachable paw position within 0.1 mm (the brief's tolerance)."""
    rng = np.random.default_rng(3)
    lo, hi = kin.limits(leg)
    for _ in range(500):
        q = rng.uniform(lo, hi)
        target = kin.forward(leg, q)
        q2, ok = kin.inverse(leg, target)
        assert ok
        assert np.all(q2 >= lo - 1e-12) and np.all(q2 <= hi + 1e-12)
        assert np.linalg.norm(kin.forward(leg, q2) - target) < 1e-4


@pytest.mark.parametrize('leg', ['lf', 'rf'])
def test_round_trip_cowling_point(kin: LegKinematics, leg: str) -> None:
    """IK for a cowling point (lower-leg frame) round-trips within 0.1 mm."""
    rng = np.random.default_rng(4)
    lo, hi = kin.limits(leg)
    for _ in range(300):
        q = rng.uniform(lo, hi)
        c = kin.cowling_point(leg, rng.uniform(0.5, 2.5))
        target = kin.forward(leg, q, point=c)
        q2, ok = kin.inverse(leg, target, point=c)
        assert ok and np.linalg.norm(kin.forward(leg, q2, point=c) - target) < 1e-4


def test_unreachable_target(kin: LegKinematics) -> None:
    """A target out of reach gives finite angles inside the limits and reachable=False."""
    for target in ([0.5, 0.06, -0.1], [0.065, 0.0625, 0.0], [0.065, 0.0625, -0.3]):
        q, ok = kin.inverse('lf', np.array(target))
        lo, hi = kin.limits('lf')
        assert not ok
        assert np.all(np.isfinite(q)) and np.all(q >= lo) and np.all(q <= hi)


def test_stretched_leg_reaches_down(kin: LegKinematics) -> None:
    """Straight below the hip at 90% of full length is reachable, with a positive knee."""
    hip = kin.robot.hip_position('lh')
    q, ok = kin.inverse('lh', hip + np.array([0.0, 0.0, -0.12]))
    assert ok and q[2] > 0


def test_cowling_horizontal_shin(kin: LegKinematics) -> None:
    """A horizontal front shin touches at arc angle 0: 25 mm behind, 40 mm below the knee
    (rUNSWift legsGeometry fbLegBase)."""
    np.testing.assert_allclose(kin.cowling_point('lf', math.pi / 2) * 1000, [-25, 4.7, -40],
                               atol=1e-9)
    np.testing.assert_allclose(kin.cowling_point('rf', math.pi / 2) * 1000, [-25, -4.7, -40],
                               atol=1e-9)


@pytest.mark.parametrize('pitch', [0.0, 0.33])
def test_cowling_point_is_lowest(kin: LegKinematics, pitch: float) -> None:
    """cowling_point() at lower_leg_inclination() is the lowest arc point (dense search)."""
    c, s = math.cos(pitch), math.sin(pitch)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])  # body pitch, nose down positive
    arc = kin.cowling_arc('lf', 2001)
    for q in ([-0.5, 0.1, 1.6], [0.2, 0.0, 1.2], [-0.3, 0.2, 1.9]):
        beta = kin.lower_leg_inclination('lf', np.array(q), body_pitch=pitch)
        z_best = (rot @ kin.forward('lf', q, point=kin.cowling_point('lf', beta)))[2]
        z_arc = min((rot @ kin.forward('lf', q, point=p))[2] for p in arc)
        assert z_best == pytest.approx(z_arc, abs=2e-6)


def test_knee_clamped_not_wrapped(kin: LegKinematics) -> None:
    """A cowling-point target too close to the shoulder folds the front knee to its upper limit
    (122°), not flipped to the lower one (−25°): inverse and inverse_preferred clamp the knee's
    branch value instead of wrapping it (φ ≈ 37° + acos(·) > 180° near the shoulder)."""
    c = kin.cowling_point('lf', 1.2)
    hip = kin.robot.hip_position('lf')
    lo, hi = kin.limits('lf')
    for d in (0.005, 0.010, 0.015):
        t = hip + np.array([0.0, 0.0, -d])
        q, ok = kin.inverse('lf', t, point=c)
        assert q[2] == pytest.approx(hi[2])
        assert kin.inverse_preferred('lf', *t.tolist(), point=c)[2] == pytest.approx(hi[2])
