"""Proprioceptive odometry from the hind feet (Röfer 2004, section 2.2), and beside it the
front legs' cowling contact: the ``odometry_estimator`` node's core.

* :mod:`.formulas` — the paper's equations and the exact variant, pure functions on arrays;
* :mod:`.steps` — frames, step phases and step results; the odometry choices;
* :mod:`.feet`, :mod:`.forearm` — joint angles to hind-paw positions and forearm contacts;
* :mod:`.config`, :mod:`.estimator`, :mod:`.pose` — the event-driven estimator and ``odom``;
* :mod:`.calibration`, :mod:`.step_log`, :mod:`.walks` — calibration for a robot's own gait.

The paper's equations are importable from here: :func:`ground_offset` (eq. 1),
:func:`swing_compensated_offset` (eq. 12), :func:`measured_speeds` (eqs. 6–8).
"""
from aibo_gait_ros.core.odometry.formulas import (ground_offset, measured_speeds,
                                                  swing_compensated_offset)

__all__ = ['ground_offset', 'measured_speeds', 'swing_compensated_offset']
