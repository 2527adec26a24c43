"""The package's exceptions: one base class, one subclass per concern."""
from __future__ import annotations


class AiboGaitError(Exception):
    """Base class of every error raised by aibo_gait_ros."""


class GaitParameterError(AiboGaitError, ValueError):
    """A gait parameter set does not fit the schema (name, value or bounds)."""


class RobotConfigError(AiboGaitError, ValueError):
    """A robot description in config/robots/ is missing or inconsistent."""


class OptimizerError(AiboGaitError, ValueError):
    """An optimizer was given inconsistent settings, bounds, fitness values or state."""


class CandidateError(OptimizerError, KeyError):
    """tell()/release() named a candidate that is not an untold member of the current batch."""


class ManagerError(AiboGaitError, ValueError):
    """Inconsistent evolution-manager settings, a robot name that is not configured, or an
    unusable checkpoint / run directory."""


class OdometryError(AiboGaitError, ValueError):
    """Odometry was given inputs of the wrong shape, or inconsistent settings."""


class FitnessError(AiboGaitError, ValueError):
    """The fitness assessment was given empty or inconsistent inputs or settings."""


class BackendError(AiboGaitError):
    """A robot backend (the sensor bridge's robot: the simulator) cannot be created or has
    failed, or was given bad options."""
