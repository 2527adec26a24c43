"""The fitness of a walked gait (Röfer 2004, section 3.1): the ``fitness_assessor`` node's core.

* :mod:`.formulas` — eqs. (13)–(15), pure functions;
* :mod:`.config` — the settings, their weights and why, and the fitness odometry per robot;
* :mod:`.assessor` — the window state machine fed message by message;
* :mod:`.pause` — ``~/pause`` calls matched to the back-switch edges they answer.

The paper's equations are importable from here: :func:`motion_error` (eq. 13),
:func:`vibration` (eq. 14), :func:`fitness` (eq. 15).
"""
from aibo_gait_ros.core.fitness.formulas import fitness, motion_error, vibration

__all__ = ['fitness', 'motion_error', 'vibration']
