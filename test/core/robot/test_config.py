"""Tests of aibo_gait_ros.core.robot: the robot descriptions in config/robots/."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from aibo_gait_ros.core.errors import RobotConfigError
from aibo_gait_ros.core.robot.config import JOINT_NAMES, JOINTS, LEGS, ROBOT_NAMES, load_robot


def test_joint_names_leg_major() -> None:
    """JOINT_NAMES is leg-major with the DESIGN §4 names."""
    assert LEGS == ('lf', 'rf', 'lh', 'rh')
    assert JOINTS == ('rotator', 'abductor', 'knee')
    assert JOINT_NAMES[:4] == ('lf_rotator', 'lf_abductor', 'lf_knee', 'rf_rotator')
    assert len(JOINT_NAMES) == 12 and JOINT_NAMES[-1] == 'rh_knee'


@pytest.mark.parametrize('name, mass', [('ers7', 1.65), ('ers210', 1.5)])
def test_total_mass_matches_sony(name: str, mass: float) -> None:
    """The mass split adds up to Sony's published total (ERS-7 1.65 kg, ERS-210 1.5 kg)."""
    assert load_robot(name).total_mass == pytest.approx(mass, abs=1e-9)


@pytest.mark.parametrize('name', ROBOT_NAMES)
def test_limits_in_radians(name: str) -> None:
    """Joint limits are Tekkotsu's degrees converted to rad (rotator -130..115 deg)."""
    r = load_robot(name)
    lo, hi = r.leg_limits('rh')
    assert lo[0] == pytest.approx(math.radians(-130)) and hi[0] == pytest.approx(math.radians(115))
    assert lo[1] == pytest.approx(math.radians(-10)) and hi[1] == pytest.approx(math.radians(88))
    assert lo[2] == pytest.approx(math.radians(-25)) and hi[2] == pytest.approx(math.radians(122))
    assert r.joint_lower.shape == (12,) and np.all(r.joint_lower < r.joint_upper)


@pytest.mark.parametrize('name', ROBOT_NAMES)
def test_hip_positions(name: str) -> None:
    """Shoulders and hips sit at x = ±65 mm, y = ±62.5 mm (Tekkotsu kin files, DESIGN §4)."""
    hips = load_robot(name).hip_positions
    np.testing.assert_allclose(hips, [[0.065, 0.0625, 0], [0.065, -0.0625, 0],
                                      [-0.065, 0.0625, 0], [-0.065, -0.0625, 0]])


def test_lower_leg_lengths() -> None:
    """Knee-to-paw vectors have Tekkotsu's lengths, 65.434 mm front and 67.647 mm hind."""
    r = load_robot('ers7')
    assert np.linalg.norm(r.paw_in_lower('lf')[[0, 2]]) == pytest.approx(0.065434)
    assert np.linalg.norm(r.paw_in_lower('rh')[[0, 2]]) == pytest.approx(0.067647)


def test_unknown_robot_raises() -> None:
    """An unknown model name raises RobotConfigError naming the known ones."""
    with pytest.raises(RobotConfigError, match='ers7'):
        load_robot('ers999')


def test_inconsistent_yaml_raises(tmp_path: Path) -> None:
    """A description with a missing section is rejected with RobotConfigError."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: bad\ngeometry: {hip_x: 65}\n')
    with pytest.raises(RobotConfigError):
        load_robot('bad', path=bad)


def _robot_file(tmp_path: Path, edit) -> Path:

    from aibo_gait_ros.core.paths import config_dir
    text = (config_dir() / 'robots' / 'ers7.yaml').read_text()
    p = tmp_path / 'robot.yaml'
    p.write_text(edit(text) if callable(edit) else edit)
    return p


@pytest.mark.parametrize('edit, reason', [
    (lambda t: t.replace('upper_leg_length: 69.5', 'upper_leg_length: .nan'),
     "geometry: 'upper_leg_length' must be a finite number"),
    (lambda t: t.replace('kp: 10.0', 'kp: 1e999'), "servo: 'kp' must be a finite number"),
    (lambda t: t.replace('rotator: [-130.0, 115.0]', 'rotator: [-130.0, abc]'),
     "joints: 'rotator' must be a number, got 'abc'"),
    (lambda t: t.replace('back_switch: true', 'back_switch: "no"'),
     "sensors: 'back_switch' must be true or false"),
    (lambda t: t.replace('  paw_radius:', '  paw_radus: 1.0\n  paw_radius:'),
     "geometry: unknown key 'paw_radus'"),
    (lambda t: t.replace('geometry:', 'geometry: [', 1), 'not valid YAML: '),
    (lambda t: t + '\nfaults: {power_off_time: 5.0}\n', "key 'faults' given twice"),
    (bytes(range(256)).decode('latin-1'), 'not valid YAML'),
])
def test_a_bad_robot_description_is_a_one_line_error(tmp_path: Path, edit, reason) -> None:
    """NaN and endless lengths and gains (they were accepted), a number that is not one (a
    ValueError traceback), a string for a switch, a key the format does not know, broken
    YAML and a section given twice: each a one-line RobotConfigError naming the file."""
    p = _robot_file(tmp_path, edit)
    with pytest.raises(RobotConfigError) as err:
        load_robot('mine', path=p)
    msg = str(err.value)
    assert msg.startswith(f'{p}: ') and reason in msg and '\n' not in msg, msg


@pytest.mark.parametrize('name', ['../../x', '/etc/passwd', 'robots/ers7', 'ers7.yaml',
                                  'ERS7', ''])
def test_a_robot_name_is_never_a_path(name: str) -> None:
    """A robot name names one of the package's robots: a name that climbs out of
    config/robots, an absolute path or a file name is an unknown robot, not a file to read
    (``-p robot:=../../x`` loaded any file); another robot's description is given by path."""
    with pytest.raises(RobotConfigError, match=r"unknown robot .* \(known: ers7, ers210;"):
        load_robot(name)
