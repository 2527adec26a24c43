"""Walking engine math: locus, overlay (eqs. 2-5), clipping, gait switch, IK round trip."""
from __future__ import annotations

import math

import numpy as np
import pytest

from aibo_gait_ros.core.engine.walking import (GaitGeometry, WalkingEngine, kinematic_top_speed,
                                               locus_profile)
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.robot.config import FRAME_DT, LEGS, is_front, load_robot
from aibo_gait_ros.core.schema import GaitSet, load_gait


def _gait(name: str) -> GaitSet:
    return load_gait(config_dir() / 'gaits' / f'{name}.yaml')


@pytest.fixture(scope='module')
def ers210():
    return load_robot('ers210')


def test_kinematic_top_speed_table1():
    """Top speeds by hand: initial 76/(0.64·max(0.5, 0.5·1.1)) mm/s, best 89.77/(0.512·0.64)."""
    assert kinematic_top_speed(_gait('ers210_table1_initial')) == pytest.approx(
        0.076 / (0.64 * 0.55))
    assert kinematic_top_speed(_gait('ers210_table1_best')) == pytest.approx(
        0.08977 / (0.512 * 0.64))


def test_locus_profile_phases():
    """Ground phase runs -1/2..+1/2 linearly on the floor; the foot is off the floor from lift
    to lowering (one sin window over 1 - ground = 0.5), the stroke swings back in the air."""
    g, lift, low = 0.5, 0.06, 0.06
    assert locus_profile(0.0, g, lift, low) == (pytest.approx(-0.5), 0.0)
    assert locus_profile(0.25, g, lift, low) == (pytest.approx(0.0), 0.0)
    u, e = locus_profile(0.53, g, lift, low)          # lift phase: rises at the stroke's end
    assert u == pytest.approx(0.5) and e == pytest.approx(math.sin(math.pi * 0.03 / 0.5))
    u, e = locus_profile(0.75, g, lift, low)           # middle of the 0.38 air phase: top
    assert u == pytest.approx(0.0, abs=1e-12) and e == pytest.approx(1.0)
    u, e = locus_profile(0.97, g, lift, low)           # lowering: descends at the stroke's start
    assert u == pytest.approx(-0.5) and e == pytest.approx(math.sin(math.pi * 0.47 / 0.5))


def test_negative_lowering_overlaps_ground_phase():
    """Table 1 best rear lowering -0.02: the foot is still above the floor at ground start, and
    lands at phase 0.02 (air window 0.53..1.02), while x already moves with the ground."""
    g, lift, low = 0.34, 0.19, -0.02
    u0, e0 = locus_profile(0.0, g, lift, low)
    assert u0 == pytest.approx(-0.5) and e0 > 0.0
    assert locus_profile(0.0201, g, lift, low)[1] == 0.0
    # continuity over the whole cycle (no jump larger than one frame's worth)
    psis = np.linspace(0, 1, 2001)
    vals = np.array([locus_profile(p % 1.0, g, lift, low) for p in psis])
    assert np.abs(np.diff(vals, axis=0)).max() < 0.01


def _stance_velocity(engine_geo: GaitGeometry, leg: str, req, phase: float) -> np.ndarray:
    h = 1e-4
    a = engine_geo.contact_points_w(phase, req)[leg]
    b = engine_geo.contact_points_w(phase + h, req)[leg]
    return (np.array(b) - np.array(a)) / (h * engine_geo.duration)


@pytest.mark.parametrize('req', [(0.15, 0.0, 0.0), (0.0, 0.05, 0.0), (0.0, 0.0, 0.4),
                                 (0.1, -0.03, -0.3)])
def test_stance_feet_move_with_the_ground(ers210, req):
    """Without slip a stance foot moves with the floor: relative velocity = -(v + ω×p) (eqs. 2-5),
    for every leg (tilt and body shift zeroed; speed ratios 1, which the paper uses to break it)."""
    v = dict(_gait('ers210_table1_initial').values)
    v.update(front_tilt=0.0, rear_tilt=0.0, rear_front_x_speed_ratio=1.0)
    geo = GaitGeometry(ers210, GaitSet('t', v))
    x, y, th = req
    for leg in LEGS:
        shift = geo.leg[leg]['shift']
        phase = (0.2 - shift) % 1.0                   # leg phase 0.2: mid ground phase
        p = geo.contact_points_w(phase, req)[leg]
        vel = _stance_velocity(geo, leg, req, phase)
        assert vel[0] == pytest.approx(-x + th * p[1], abs=2e-3)
        assert vel[1] == pytest.approx(-y - th * p[0], abs=2e-3)
        assert vel[2] == pytest.approx(0.0, abs=1e-9)


def test_hind_overlay_is_paper_eqs_2_to_5(ers210):
    """With |p_x| = p_y = r the hind strokes are eqs. (2)-(5): x_l = -x+rθ, y_l = -y+rθ,
    x_r = -x-rθ, y_r = -y+rθ (velocities of the feet relative to the body)."""
    v = dict(_gait('ers210_table1_initial').values)
    v.update(rear_tilt=0.0, rear_front_x_speed_ratio=1.0, rear_front_y_speed_ratio=1.0)
    geo = GaitGeometry(ers210, GaitSet('t', v))
    r = 0.07
    for leg in ('lh', 'rh'):                           # put the hind loci at (-r, ±r)
        geo.leg[leg]['nx'] = -r
        geo.leg[leg]['ny'] = r if leg == 'lh' else -r
    x, y, th = 0.1, 0.02, 0.3
    for leg, ex, ey in (('lh', -x + r * th, -y + r * th), ('rh', -x - r * th, -y + r * th)):
        phase = (0.2 - geo.leg[leg]['shift']) % 1.0
        vel = _stance_velocity(geo, leg, (x, y, th), phase)
        assert vel[0] == pytest.approx(ex, abs=1e-6) and vel[1] == pytest.approx(ey, abs=1e-6)


def test_request_clipped_and_reported(ers210):
    """A request beyond reach is clipped to the top speed; requested and executed both reported."""
    g = _gait('ers210_table1_initial')
    e = WalkingEngine(ers210, g)
    e.set_request(0.45, 0.0, 0.0)
    for _ in range(200):
        out = e.step()
    assert out.requested.tolist() == [0.45, 0.0, 0.0]
    assert out.executed[0] == pytest.approx(kinematic_top_speed(g))
    e.set_request(0.05, 0.0, 0.0)                      # inside the reach: executed as asked
    for _ in range(200):
        out = e.step()
    assert out.executed[0] == pytest.approx(0.05)


@pytest.mark.parametrize('first, second', [('ers210_table1_initial', 'ers210_table1_best'),
                                           ('ers210_table1_best', 'ers210_table1_initial')])
def test_step_phase_and_gait_switch_at_step_boundary(ers210, first, second):
    """set_gait takes over at the next step start; step index and id change there; across the
    switch no joint target steps more than 0.17 rad in a frame and no per-frame step changes by
    more than 0.12 rad from the previous frame's (fixed bounds: the best set's own fastest
    motion is 0.167 rad/frame — its front air phase swings 90 mm in 13 frames, cos profile
    peak π/2·90/13 ≈ 11 mm/frame at a ~70 mm lever — and its own largest change of step 0.10;
    a jump of J rad in one frame raises the second difference by J: a 0.74 rad spike fails)."""
    a, b = _gait(first), _gait(second)
    e = WalkingEngine(ers210, a)
    e.set_request(0.45, 0.0, 0.0)
    outs = [e.step() for _ in range(100)]
    e.set_gait(b)
    assert e.step().gait_id == first
    outs += [e.step() for _ in range(300)]
    first_new = next(o for o in outs if o.gait_id == second)
    assert first_new.step_start and first_new.phase < FRAME_DT / b['step_duration']
    q = np.array([o.joint_targets for o in outs])[50:]
    assert np.abs(np.diff(q, axis=0)).max() <= 0.17
    assert np.abs(np.diff(q, 2, axis=0)).max() <= 0.12
    starts = [o.step_index for o in outs if o.step_start]
    assert starts == sorted(starts) and len(starts) >= 4
    # steps of the new gait last its step duration (± one frame: the phase is a float sum)
    idx = [i for i, o in enumerate(outs) if o.step_start and o.gait_id == second]
    assert abs(idx[1] - idx[0] - round(b['step_duration'] / FRAME_DT)) <= 1


@pytest.mark.parametrize('robot_name', ['ers7', 'ers210'])
def test_ik_fk_round_trip_workspace(robot_name):
    """The engine's per-frame IK (LegKinematics.inverse_preferred) round-trips within 0.1 mm:
    FK of random in-limit angles on its branch (paw ball; front legs also a cowling point),
    then IK, reproduces the point."""
    robot = load_robot(robot_name)
    kin = LegKinematics(robot)
    rng = np.random.default_rng(1)
    n_checked = 0
    for leg in LEGS:
        lo, hi = kin.limits(leg)
        points = [kin.paw_point(leg)] + ([kin.cowling_point(leg, 1.2)] if is_front(leg) else [])
        for point in points:
            # the solver's knee branch is q3 >= phi, phi = atan2(b, a) of the knee equation
            # |v|^2 = |k|^2 + |c|^2 + 2 (a cos q3 + b sin q3) (mirrored frame, kinematics doc)
            m = np.array([1.0 if is_front(leg) else -1.0, 1.0 if leg[0] == 'l' else -1.0, 1.0])
            c = m * point
            kx, kz = robot.knee_offset, -robot.upper_leg_length
            phi = math.atan2(kz * c[0] - kx * c[2], kx * c[0] + kz * c[2])
            for _ in range(150):
                q = rng.uniform(lo, hi)
                q[2] = rng.uniform(max(lo[2], phi + 0.05), hi[2])
                p = kin.forward(leg, q, point=point)
                q2 = kin.inverse_preferred(leg, *p.tolist(), point=point)
                p2 = kin.forward(leg, np.array(q2), point=point)
                assert np.linalg.norm(p2 - p) < 1e-4
                n_checked += 1
    assert n_checked == 150 * 6


def test_unreachable_targets_no_nan(ers210):
    """Far, near and degenerate targets give finite angles inside the joint limits."""
    kin = LegKinematics(ers210)
    for leg in LEGS:
        lo, hi = kin.limits(leg)
        for t in [(1.0, 0.0, -1.0), (0.065, 0.0625, 0.0), (0.0, 0.0, 0.0), (0.065, 0.3, -0.01)]:
            q = np.array(kin.inverse_preferred(leg, *t, point=kin.cowling_point(leg, 1.2)))
            assert np.all(np.isfinite(q)) and np.all(q >= lo) and np.all(q <= hi)


@pytest.mark.parametrize('gait', ['ers210_table1_initial', 'ers210_table1_best'])
def test_front_legs_rest_on_forearm_paws_clear(ers210, gait):
    """Knee walking by construction: with the front paw at its locus centre, the lowest point of
    the forearm (200 samples of the cowling arc, and the elbow ball) lies on the engine's floor
    within 0.5 mm, and the paw ball's bottom GaitGeometry.knee_drop (> 5 mm) above it — the
    paper: "the feet never have contact to the ground"."""
    kin = LegKinematics(ers210)
    geo = GaitGeometry(ers210, _gait(gait), kin)
    c, s = geo.cos_pitch, geo.sin_pitch
    p = geo.leg['lf']
    up = np.array(geo.up_in_body())
    paw_bottom = np.array(geo.to_body((p['nx'], p['ny'], p['nz'])))
    q = np.array(kin.inverse_preferred('lf', *(paw_bottom + ers210.paw_radius * up).tolist()))

    def height(pt):
        return -s * pt[0] + c * pt[2] - geo.ground_z

    arc = kin.cowling_arc('lf', 200)
    low = min(height(kin.forward('lf', q, point=a)) for a in arc)
    low = min(low, height(kin.knee('lf', q)) - ers210.knee_radius)
    paw = height(kin.forward('lf', q)) - ers210.paw_radius
    assert abs(low) < 5e-4
    assert geo.knee_drop > 0.005 and paw == pytest.approx(geo.knee_drop, abs=5e-4)
