"""Helpers shared by the simulator tests (setup.cfg puts test/ on the python path)."""
from __future__ import annotations

import math

import numpy as np

from aibo_gait_ros.core.robot.config import LEGS


def trot(q0: np.ndarray, t: float, amp: float, lift: float = 0.5, freq: float = 2.0) -> np.ndarray:
    """Sinusoidal joint targets, diagonal pairs (lf+rh, rf+lh) in phase: the rotator swings the
    paw towards the front while the knee lifts it (swing), backwards while it is down (stance).
    amp > 0 walks forward, amp < 0 backward (rotator signs per kinematics docstring)."""
    q = q0.copy()
    for i, leg in enumerate(LEGS):
        th = 2 * math.pi * freq * t + (0.0 if leg in ('lf', 'rh') else math.pi)
        sign = -1.0 if leg[1] == 'f' else 1.0     # front rotator + is forward, hind + backward
        q[3 * i] += sign * amp * math.cos(th)
        q[3 * i + 2] += lift * max(0.0, math.sin(th))
    return q
