"""The sensor bridge's backend registry: which robots the bridge can drive, and their options.

A backend is a :class:`~aibo_gait_ros.core.robot.backend.RobotBackend`; the registry holds the
MuJoCo Aibo, ``sim``. Each backend registers a
:class:`~aibo_gait_ros.core.robot.backend.BackendSpec`: its name, the dataclass
of its options — flat fields, which the bridge node declares as its own parameters (a field's
``metadata['doc']`` is the parameter's description, ``metadata['range']`` its range) — and a
factory ``create(robot, options, seed)``. The bridge looks the backend up by name and never
branches on it. Specs load lazily, so that a bridge imports only the backend it drives.
"""
from __future__ import annotations

from typing import Any, Callable

from aibo_gait_ros.core.errors import BackendError
from aibo_gait_ros.core.robot.backend import BackendSpec, RobotBackend
from aibo_gait_ros.core.robot.config import RobotConfig


def _sim() -> BackendSpec:
    from aibo_gait_ros.core.sim.backend import SIM_BACKEND
    return SIM_BACKEND


#: name -> loader of its BackendSpec
BACKENDS: dict[str, Callable[[], BackendSpec]] = {'sim': _sim}


def backend_spec(name: str) -> BackendSpec:
    """The spec of backend ``name``; a clear error for an unknown one."""
    try:
        loader = BACKENDS[name]
    except KeyError:
        raise BackendError(f'unknown backend {name!r} (known: {", ".join(sorted(BACKENDS))})'
                           ) from None
    return loader()


def create_backend(name: str, robot: RobotConfig, options: Any = None, *,
                   seed: int = 0) -> RobotBackend:
    """Create backend ``name`` for ``robot`` with its ``options`` (default: the defaults)."""
    spec = backend_spec(name)
    return spec.create(robot, spec.options() if options is None else options, int(seed))
