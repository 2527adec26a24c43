"""The package's layering: setup.cfg's import-linter contracts hold on the installed package,
each breaks when a module violates it, and no module imports another's private names."""
from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SOURCE = Path(__file__).resolve().parents[1]
CONFIG = SOURCE / 'setup.cfg'
LINT = Path(sys.prefix) / 'bin' / 'lint-imports'


def installed_package() -> Path:
    import aibo_gait_ros
    return Path(aibo_gait_ros.__file__).parent


def lint(cwd: Path, pythonpath: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if pythonpath is not None:
        env['PYTHONPATH'] = str(pythonpath)
    return subprocess.run([str(LINT), '--no-logo', '--no-cache', str(CONFIG)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def test_the_import_contracts_hold(tmp_path):
    """lint-imports keeps all five contracts of setup.cfg (layers; a pure core; the core's own
    layers; MuJoCo only where simulated; no cycles) on the installed package."""
    r = lint(tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'Contracts: 5 kept, 0 broken.' in r.stdout, r.stdout


@pytest.mark.parametrize('module, line, contract', [
    ('core/errors.py', 'import rclpy', 'the core imports no ROS'),
    ('core/robot/config.py', 'import aibo_gait_ros.nodes.common', 'cli > bench > learn'),
    ('core/odometry/calibration.py', 'import aibo_gait_ros.core.sim.aibo_sim',
     'only the simulator'),
    ('core/fitness/formulas.py', 'import aibo_gait_ros.core.evolution.paper',
     "the core's own layers"),
    ('core/odometry/steps.py', 'import aibo_gait_ros.core.odometry.estimator',
     'no import cycle'),
])
def test_a_violation_breaks_its_contract(tmp_path, module, line, contract):
    """The contracts can fail: one import added to a copy of the package breaks the contract
    that forbids it (and lint-imports exits non-zero naming it)."""
    site = tmp_path / 'site'
    shutil.copytree(installed_package(), site / 'aibo_gait_ros',
                    ignore=shutil.ignore_patterns('__pycache__', '*.so'))
    target = site / 'aibo_gait_ros' / module
    target.write_text(target.read_text() + f'\n{line}  # injected by the test\n')
    r = lint(tmp_path, pythonpath=site)
    assert r.returncode != 0, r.stdout
    broken = [ln for ln in r.stdout.splitlines() if ln.rstrip().endswith('BROKEN')]
    assert any(ln.startswith(contract) for ln in broken), r.stdout


def test_no_module_imports_a_private_name_of_another():
    """``from aibo_gait_ros.x import _name`` appears nowhere in the package: what modules share
    is public."""
    offenders = []
    for path in installed_package().rglob('*.py'):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or '').startswith('aibo_gait_ros'):
                offenders += [f'{path.name}: {node.module}.{a.name}' for a in node.names
                              if a.name.startswith('_')]
    assert not offenders, offenders
