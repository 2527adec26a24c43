"""Motion-request scenarios: what the motion requester asks the walking engine for.

A scenario maps time since start (s, node clock) to a request (x m/s, y m/s, theta rad/s)
in the body frame. Pluggable: a ``Protocol`` plus the ``SCENARIOS`` registry.

"As fast as possible" asks more than any gait can do (docs/design.md: 0.6 m/s for the
ERS-7, 0.45 m/s for the ERS-210, above the paper's 400 / 311 mm/s), so that the fitness's
motion error is the shortfall and rewards speed.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol

import numpy as np

from aibo_gait_ros.core.errors import AiboGaitError

AS_FAST_AS_POSSIBLE = {'ers7': 0.6, 'ers210': 0.45}   # m/s, docs/design.md


class ScenarioError(AiboGaitError, ValueError):
    """An unknown scenario or a bad scenario setting."""


class Scenario(Protocol):
    name: str

    def request(self, t: float) -> np.ndarray:
        """The request (x, y, theta) at time t since the scenario started."""


@dataclass(frozen=True)
class Constant:
    """One constant request for the whole run (``forward``, ``backward``, ``fixed``)."""

    name: str
    value: tuple[float, float, float]

    def request(self, t: float) -> np.ndarray:
        return np.array(self.value, dtype=float)


def _forward(robot: str, speed: float | None, **_: object) -> Scenario:
    return Constant('forward', (speed if speed is not None else AS_FAST_AS_POSSIBLE[robot], 0.0, 0.0))


def _backward(robot: str, speed: float | None, **_: object) -> Scenario:
    v = speed if speed is not None else AS_FAST_AS_POSSIBLE[robot]
    return Constant('backward', (-abs(v), 0.0, 0.0))


def _fixed(robot: str, speed: float | None, request: tuple[float, float, float] | None = None,
           **_: object) -> Scenario:
    if request is None:
        raise ScenarioError("scenario 'fixed' needs a request (x, y, theta)")
    if len(request) != 3 or not np.all(np.isfinite(request)):
        raise ScenarioError(f"scenario 'fixed': request must be 3 finite numbers, got {request!r}")
    return Constant('fixed', tuple(float(v) for v in request))


SCENARIOS: dict[str, Callable[..., Scenario]] = {
    'forward': _forward,
    'backward': _backward,
    'fixed': _fixed,
}


def make_scenario(name: str, *, robot: str = 'ers7', speed: float | None = None,
                  request: tuple[float, float, float] | None = None,
                  rng: np.random.Generator | None = None) -> Scenario:
    """A scenario by name (``SCENARIOS``); ``rng`` seeds scenarios that draw requests."""
    if name not in SCENARIOS:
        raise ScenarioError(f'unknown scenario {name!r}; choose one of {sorted(SCENARIOS)}')
    if robot not in AS_FAST_AS_POSSIBLE:
        raise ScenarioError(f'unknown robot {robot!r}; choose one of {sorted(AS_FAST_AS_POSSIBLE)}')
    return SCENARIOS[name](robot=robot, speed=speed, request=request, rng=rng)


def as_fast_as_possible(robot_name: str) -> tuple[float, float, float]:
    """docs/design.md: 0.6 m/s (ERS-7), 0.45 m/s (ERS-210) forward."""
    return (0.6 if robot_name == 'ers7' else 0.45, 0.0, 0.0)
