"""Tests of aibo_gait_ros.core.sim.model: the MJCF generated from config/robots/*.yaml."""
from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from aibo_gait_ros.core.errors import BackendError
from aibo_gait_ros.core.robot.kinematics import LegKinematics
from aibo_gait_ros.core.robot.config import JOINT_NAMES, LEGS, ROBOT_NAMES, load_robot
from aibo_gait_ros.core.sim import AiboSim, SimOptions, build_mjcf, build_model


@pytest.mark.parametrize('name', ROBOT_NAMES)
def test_mjcf_uses_radians_and_yaml_limits(name: str) -> None:
    """The MJCF sets angle="radian" and its joint ranges equal the yaml limits in rad."""
    robot = load_robot(name)
    assert '<compiler angle="radian" autolimits="true"/>' in build_mjcf(robot)
    m = build_model(robot)
    for i, jn in enumerate(JOINT_NAMES):
        lo, hi = m.jnt_range[m.joint(jn).id]
        assert lo == pytest.approx(robot.joint_lower[i], abs=1e-5)
        assert hi == pytest.approx(robot.joint_upper[i], abs=1e-5)
    assert m.jnt_range[m.joint('lf_rotator').id][1] == pytest.approx(math.radians(115), abs=1e-5)


@pytest.mark.parametrize('name', ROBOT_NAMES)
def test_mujoco_kinematics_equals_leg_kinematics(name: str) -> None:
    """MuJoCo's paw positions equal LegKinematics.forward within 1 µm for random poses."""
    robot = load_robot(name)
    kin = LegKinematics(robot)
    m = build_model(robot)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(5)
    for _ in range(20):
        q = rng.uniform(robot.joint_lower, robot.joint_upper)
        d.qpos[:7] = [0, 0, 0, 1, 0, 0, 0]
        for i, jn in enumerate(JOINT_NAMES):
            d.qpos[m.jnt_qposadr[m.joint(jn).id]] = q[i]
        mujoco.mj_kinematics(m, d)
        for i, leg in enumerate(LEGS):
            np.testing.assert_allclose(d.geom(f'{leg}_paw').xpos, kin.forward(leg, q[3 * i:3 * i + 3]),
                                       atol=1e-6)
            np.testing.assert_allclose(d.body(f'{leg}_lower').xpos, kin.knee(leg, q[3 * i:3 * i + 3]),
                                       atol=1e-6)


@pytest.mark.parametrize('name, mass', [('ers7', 1.65), ('ers210', 1.5)])
def test_model_mass(name: str, mass: float) -> None:
    """The compiled model weighs Sony's total (ERS-7 1.65 kg, ERS-210 1.5 kg)."""
    m = build_model(load_robot(name))
    assert m.body_subtreemass[m.body('trunk').id] == pytest.approx(mass, abs=1e-6)


def test_cowling_only_on_front_legs() -> None:
    """Front lower legs carry cowl_segments capsules along the arc; hind legs none."""
    robot = load_robot('ers7')
    m = build_model(robot)
    names = [m.geom(g).name for g in range(m.ngeom)]
    for leg in ('lf', 'rf'):
        assert sum(n.startswith(f'{leg}_cowl') for n in names) == robot.cowl_segments
    assert not any(n.startswith(('lh_cowl', 'rh_cowl')) for n in names)


def test_cowling_surface_on_arc() -> None:
    """The cowling capsules' outer surface lies on the 65 mm arc (rUNSWift) at their midpoints."""
    robot = load_robot('ers7')
    m = build_model(robot)
    centre = np.array([robot.cowl_center_forward, 0, -robot.cowl_center_down])
    for i in range(robot.cowl_segments):
        g = m.geom(f'lf_cowl{i}').id
        mid = m.geom_pos[g]
        r_axis = np.linalg.norm((mid - centre)[[0, 2]])
        half = m.geom_size[g][1]
        # chord midpoint sits inside the arc by r - sqrt(r² - half²)
        r = robot.cowl_radius - robot.cowl_width
        assert r_axis == pytest.approx(math.sqrt(r * r - half * half), abs=1e-6)
        assert m.geom_size[g][0] == pytest.approx(robot.cowl_width)


def test_actuators_are_torque_limited_servos() -> None:
    """Each joint has a position servo with the yaml's kp and ±torque limit."""
    robot = load_robot('ers7')
    m = build_model(robot)
    assert m.nu == 12
    for jn in JOINT_NAMES:
        a = m.actuator(jn)
        assert a.gainprm[0] == pytest.approx(robot.servo.kp)
        assert tuple(a.forcerange) == pytest.approx((-robot.servo.torque_limit,
                                                    robot.servo.torque_limit))


def test_physics_step_at_most_2ms() -> None:
    """The default 4 substeps give a 2 ms physics step; 3 substeps (2.67 ms) are refused."""
    sim = AiboSim(load_robot('ers7'), options=SimOptions(substeps=4))
    assert sim.model.opt.timestep == pytest.approx(0.002)
    with pytest.raises(BackendError):
        AiboSim(load_robot('ers7'), options=SimOptions(substeps=3))


@pytest.mark.parametrize('name', ROBOT_NAMES)
def test_rubber_paws_plastic_shell_friction(name: str) -> None:
    """Paw balls slide with the yaml's contact.friction (rubber 0.9), every other robot geom
    with contact.shell_friction (plastic 0.4), and the floor carries the smaller value, so that
    MuJoCo's max-combination gives each floor contact its robot part's friction."""
    import yaml

    from aibo_gait_ros.core.paths import config_dir
    from aibo_gait_ros.core.sim.model import shell_friction

    robot = load_robot(name)
    with open(config_dir() / 'robots' / f'{name}.yaml', encoding='utf-8') as f:
        shell = float(yaml.safe_load(f)['contact']['shell_friction'])
    assert shell_friction(robot) == pytest.approx(shell)
    m = build_model(robot)
    paw = robot.contact.friction[0]
    assert shell < paw   # the reason for the split: plastic slides, rubber grips
    floor = m.geom('floor').id
    assert m.geom_friction[floor, 0] == pytest.approx(min(paw, shell))
    for g in range(m.ngeom):
        if g == floor or m.geom_contype[g] == 0:
            continue
        want = paw if m.geom(g).name.endswith('_paw') else shell
        assert m.geom_friction[g, 0] == pytest.approx(want), m.geom(g).name
    # standing low (paws 90 mm under the hips) the forearms' paw ends rest on the floor too:
    # each contact uses its robot part's value
    from aibo_gait_ros.core.sim import standing_pose

    sim = AiboSim(robot, seed=0)
    sim.reset(standing_pose(robot, height=0.09))
    d = sim.data
    mus = {sim.model.geom(int(c.geom[1] if c.geom[0] == floor else c.geom[0])).name:
           float(c.friction[0]) for c in d.contact[:d.ncon]}
    assert any(k.endswith('_paw') for k in mus) and any('_cowl' in k for k in mus), mus
    for k, mu in mus.items():
        assert mu == pytest.approx(paw if k.endswith('_paw') else shell), k
