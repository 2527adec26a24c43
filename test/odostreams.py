"""A synthetic trot for the odometry tests (setup.cfg puts test/ on the python path): hind
feet that stand still on the ground while the body moves with a constant twist, and the
matching step_phase samples."""
from __future__ import annotations

import math

import numpy as np

from aibo_gait_ros.core.odometry.steps import JointFrame, PhaseSample

DT = 0.008


P0_LEFT = (-0.04, 0.075)
P0_RIGHT = (-0.04, -0.075)


def _body(twist, t):
    vx, vy, w = twist
    th = w * t
    if abs(w) > 1e-12:
        x = (vx * math.sin(th) - vy * (1 - math.cos(th))) / w
        y = (vx * (1 - math.cos(th)) + vy * math.sin(th)) / w
    else:
        x, y = vx * t, vy * t
    return np.array([x, y]), th


def trot(twist, n_steps=5, n=60, contact=0.5, left_contact=None, right_contact=None):
    """Frames (stamps, left (N,2), right (N,2), contact_left, contact_right) of a trot.

    A step has n frames; the left foot stands from phase 0, the right from phase 0.5, each for
    round(contact·n) frames. Returns n_steps·n + 1 frames starting at t = 0 (a step start).
    """
    vx, vy, w = twist

    def u(p):
        return np.array([-vx + w * p[1], -vy - w * p[0]])

    first, last = -3 * n, (n_steps + 3) * n
    idx = np.arange(first, last)
    out = {}
    for name, p0, off, frac in (('l', np.array(P0_LEFT), 0, left_contact),
                                ('r', np.array(P0_RIGHT), n // 2, right_contact)):
        k_frames = int(round((contact if frac is None else frac) * n))
        pos = np.full((len(idx), 2), np.nan)
        con = np.zeros(len(idx), dtype=bool)
        segs = []
        for k in range(-4, n_steps + 4):
            s = k * n + off
            if k_frames == 0:
                continue
            ptd = p0 - u(p0) * (k_frames - 1) * DT / 2
            x, th = _body(twist, s * DT)
            rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
            segs.append((s, s + k_frames, x + rot @ ptd))
        for j, i in enumerate(idx):
            for s, e, q in segs:
                if s <= i < e:
                    x, th = _body(twist, i * DT)
                    rot_t = np.array([[math.cos(th), math.sin(th)], [-math.sin(th), math.cos(th)]])
                    pos[j] = rot_t @ (q - x)
                    con[j] = True
        if not segs:
            pos[:] = p0
        for (s, e, _), (s2, _, _) in zip(segs, segs[1:]):
            a, b = e - 1 - first, s2 - first
            if b >= len(idx):
                continue
            for j in range(max(a + 1, 0), min(b, len(idx))):
                f = (j - a) / (b - a)
                pos[j] = (1 - f) * pos[a] + f * pos[b]
        keep = (idx >= 0) & (idx <= n_steps * n)
        out[name] = (pos[keep], con[keep])
    stamps = idx[(idx >= 0) & (idx <= n_steps * n)] * DT
    return stamps, out['l'][0], out['r'][0], out['l'][1], out['r'][1]


def phases(stamps, n, requested, executed=None, gait='g1'):
    """step_phase samples for every frame: a step start every n frames."""
    executed = requested if executed is None else executed
    req = np.broadcast_to(np.asarray(requested, dtype=float), (len(stamps), 3))
    exe = np.broadcast_to(np.asarray(executed, dtype=float), (len(stamps), 3))
    return [PhaseSample(float(t), gait, i // n, (i % n) / n, i % n == 0, req[i], exe[i])
            for i, t in enumerate(stamps)]


def run(est, stamps, left, right, cl, cr, samples=None):
    """Feed frames (and phase samples) in stamp order; return all StepUpdates."""
    out = []
    for i, t in enumerate(stamps):
        out += est.add_frame(JointFrame(float(t), left[i], right[i], bool(cl[i]), bool(cr[i])))
        if samples is not None:
            out += est.add_phase(samples[i])
    return out
