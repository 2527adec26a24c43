"""Where the package's data files (``config/``, ``bags/``) live."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from aibo_gait_ros.core.errors import AiboGaitError

PACKAGE = 'aibo_gait_ros'


def share_dir() -> Path:
    """Directory holding ``config/`` and ``bags/``.

    Looked up in this order: ``$AIBO_GAIT_SHARE``; the source checkout this module
    sits in (a development tree); ``<prefix>/share/aibo_gait_ros`` of the running
    interpreter (pip install); the ament prefixes on ``AMENT_PREFIX_PATH`` (colcon).
    """
    env = os.environ.get('AIBO_GAIT_SHARE')
    if env:
        return Path(env)
    source_root = Path(__file__).resolve().parents[2]
    if (source_root / 'config' / 'gait_parameters.yaml').is_file() and (
            source_root / 'package.xml').is_file():
        return source_root
    candidates = [Path(sys.prefix) / 'share' / PACKAGE]
    candidates += [Path(p) / 'share' / PACKAGE
                   for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    # A colcon install: <install>/<pkg>/lib/python3.X/site-packages/aibo_gait_ros/core
    candidates.append(Path(__file__).resolve().parents[5] / 'share' / PACKAGE)
    for c in candidates:
        if (c / 'config' / 'gait_parameters.yaml').is_file():
            return c
    raise FileNotFoundError(
        'aibo_gait_ros data files not found: set AIBO_GAIT_SHARE or install the package')


def config_dir() -> Path:
    """The ``config/`` directory (schema, gaits, robots)."""
    return share_dir() / 'config'


#: each robot's start gait in config/gaits/: the ERS-7's hand-tuned set, and Table 1's initial
#: set of the paper for the ERS-210
DEFAULT_GAITS = {'ers7': 'ers7_initial', 'ers210': 'ers210_table1_initial'}


def default_gait(robot: str) -> Path:
    """The start gait of ``robot`` (:data:`DEFAULT_GAITS`): the one lookup every node and
    command uses. A robot without one is a :class:`~aibo_gait_ros.core.errors.AiboGaitError`."""
    try:
        name = DEFAULT_GAITS[robot]
    except KeyError:
        raise AiboGaitError(f'no default gait for robot {robot!r} (known: '
                            f'{", ".join(sorted(DEFAULT_GAITS))}); give a gait file') from None
    return config_dir() / 'gaits' / f'{name}.yaml'
