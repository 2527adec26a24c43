"""The sensor bridge's backend registry (core.bridge.backends): backends by name, their options."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aibo_gait_ros.core.bridge.backends import BACKENDS, backend_spec, create_backend
from aibo_gait_ros.core.errors import BackendError
from aibo_gait_ros.core.robot.backend import RobotBackend
from aibo_gait_ros.core.robot.config import load_robot
from aibo_gait_ros.core.sim import AiboSim


def test_backend_registry_and_protocol() -> None:
    """The registry's 'sim' backend is an AiboSim behind the RobotBackend protocol, started at
    its options' start pose; its options reject an unknown key; an unknown backend is a clear
    error."""
    spec = backend_spec('sim')
    options = spec.parse_options({'start_pose': [0.5, -0.2, 0.3], 'noise': False})
    sim = create_backend('sim', load_robot('ers210'), options, seed=1)
    assert isinstance(sim, RobotBackend) and isinstance(sim.sim, AiboSim)
    frame = sim.reset()
    np.testing.assert_allclose(frame.truth.pose[:2], (0.5, -0.2), atol=0.01)
    with pytest.raises(BackendError, match='unknown option'):
        spec.parse_options({'substeps': 8})
    with pytest.raises(BackendError, match='unknown backend'):
        create_backend('nonexistent', load_robot('ers210'))


def test_every_backends_options_are_flat_documented_parameters():
    """Each registered backend's options are flat fields (what the bridge declares as
    parameters), each with a description, and their defaults build the options."""
    for name in BACKENDS:
        spec = backend_spec(name)
        assert spec.name == name
        for f in dataclasses.fields(spec.options):
            assert len(f.metadata.get('doc', '')) > 10, f.name
        assert spec.parse_options({}) == spec.options()


def test_bad_sim_options_are_backend_errors():
    """A start pose that is not three finite numbers is refused with its reason."""
    spec = backend_spec('sim')
    for pose in ([0.0, 0.0], [0.0, float('nan'), 0.0]):
        with pytest.raises(BackendError, match='start_pose'):
            spec.parse_options({'start_pose': pose})
