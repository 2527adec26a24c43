"""AiboSim against a committed reference: every output bit-identical to the recorded stream.

The scenarios cover every per-frame path of ``AiboSim.step``: trotting with noise, the field
protocol (press, the hand's lift, turn and lower, release), a push that tips the robot over,
the overload power-off and restart, a direct ``power_off``, a reseeding reset, noise and the
protocol switched off, commands beyond the joint limits, and the ERS-210. Every field of every
``SensorFrame`` (its ``GroundTruth`` included), the statistics accessors and MuJoCo's state
(qpos, qvel, qacc_warmstart, ctrl, time) are hashed per block of frames, with dtype, shape
and Python type, so any change of a value, a type or of the noise draws fails, and the block
and field say where. Frames are hashed only after the whole scenario ran, so a frame whose
arrays alias a buffer the simulator reuses would fail too.

``sim-reference.json`` beside this module was written by this module from the simulator as
it was before its per-frame work was restructured; regenerate it only for an intended change
of numerics::

    .venv/bin/python test/core/sim/test_reference_stream.py --write
"""
from __future__ import annotations

import hashlib
import json
import math
import sys
from pathlib import Path
from typing import Any, Callable, Iterator

import numpy as np

from aibo_gait_ros.core.robot.config import LEGS, load_robot
from aibo_gait_ros.core.sim import AiboSim, FaultOptions, FieldOptions, NoiseOptions, \
    SimOptions, standing_pose

REFERENCE = Path(__file__).resolve().parent / 'sim-reference.json'
BLOCK = 100   # frames per hash block

_FRAME_FIELDS = ('stamp', 'joint_positions', 'paw_contacts', 'acceleration', 'back_switch',
                 'alive')
_TRUTH_FIELDS = ('pose', 'twist', 'position', 'orientation', 'body_height', 'pitch', 'roll',
                 'paw_contact', 'paw_force', 'paw_slip', 'leg_contact', 'leg_slip',
                 'contact_fraction', 'leg_contact_fraction', 'fallen', 'joint_torques')


def _trot(q0: np.ndarray, t: float, amp: float, lift: float = 0.5,
          freq: float = 2.0) -> np.ndarray:
    q = q0.copy()
    for i, leg in enumerate(LEGS):
        th = 2 * math.pi * freq * t + (0.0 if leg in ('lf', 'rh') else math.pi)
        sign = -1.0 if leg[1] == 'f' else 1.0
        q[3 * i] += sign * amp * math.cos(th)
        q[3 * i + 2] += lift * max(0.0, math.sin(th))
    return q


def _value_bytes(v: Any) -> bytes:
    """Bytes of a value with its type: arrays by dtype, shape and data; scalars by repr."""
    if isinstance(v, np.ndarray):
        return f'{v.dtype.str}{v.shape}'.encode() + np.ascontiguousarray(v).tobytes()
    return f'{type(v).__name__}:{float(v).hex() if isinstance(v, float) else repr(v)}'.encode()


class _Recorder:
    """Collects (field, value) rows per frame; hashes them per block at the end."""

    def __init__(self) -> None:
        self.rows: list[list[tuple[str, Any]]] = []

    def frame(self, sim: AiboSim, f: Any) -> None:
        d = sim.data
        row: list[tuple[str, Any]] = [(k, getattr(f, k)) for k in _FRAME_FIELDS]
        row.append(('truth_type', type(f.truth).__name__))
        row += [(f'truth.{k}', getattr(f.truth, k)) for k in _TRUTH_FIELDS]
        # copies: the simulator's own state, not part of the frame
        row += [('contact_fraction()', sim.contact_fraction().copy()),
                ('leg_contact_fraction()', sim.leg_contact_fraction().copy()),
                ('mean_slip()', sim.mean_slip().copy()),
                ('field.phase', sim.field.phase), ('field.turns', sim.field.turns),
                ('power_offs', sim.power_offs),
                ('qpos', d.qpos.copy()), ('qvel', d.qvel.copy()),
                ('qacc_warmstart', d.qacc_warmstart.copy()), ('ctrl', d.ctrl.copy()),
                ('time', float(d.time))]
        self.rows.append(row)

    def digest(self) -> dict[str, Any]:
        blocks = []
        for b in range(0, len(self.rows), BLOCK):
            per_field: dict[str, Any] = {}
            for row in self.rows[b:b + BLOCK]:
                for k, v in row:
                    per_field.setdefault(k, hashlib.sha256()).update(_value_bytes(v))
            blocks.append({k: h.hexdigest()[:16] for k, h in per_field.items()})
        phases = sorted({v for row in self.rows for k, v in row if k == 'field.phase'})
        alive = [v for row in self.rows for k, v in row if k == 'alive']
        return {'frames': len(self.rows), 'phases': phases,
                'dead_frames': int(sum(not a for a in alive)), 'blocks': blocks}


def _field_walk(rec: _Recorder) -> None:
    """ERS-7, noise on, started 0.5 m before the +x end: the whole protocol, twice round."""
    robot = load_robot('ers7')
    sim = AiboSim(robot, seed=3)
    q0 = standing_pose(robot)
    rec.frame(sim, sim.reset(q0, x=1.6, y=0.3, yaw=0.1))
    for k in range(1600):
        rec.frame(sim, sim.step(_trot(q0, (k + 1) * 0.008, 0.25)))


def _fall(rec: _Recorder) -> None:
    """ERS-7 pushed over at 0.5 s; protocol off so only the push applies an external force."""
    robot = load_robot('ers7')
    opts = SimOptions(field=FieldOptions(enabled=False), faults=FaultOptions(fall_at=0.5))
    sim = AiboSim(robot, seed=11, options=opts)
    q0 = standing_pose(robot)
    rec.frame(sim, sim.reset())
    for k in range(400):
        rec.frame(sim, sim.step(_trot(q0, (k + 1) * 0.008, 0.15)))


def _overload(rec: _Recorder) -> None:
    """ERS-7 with a jammed servo: overload power-off and restart, then a direct power_off."""
    robot = load_robot('ers7')
    opts = SimOptions(faults=FaultOptions(overload=True, overload_time=0.2, power_off_time=0.5))
    sim = AiboSim(robot, seed=5, options=opts)
    q0 = standing_pose(robot)
    f = sim.reset(q0)
    rec.frame(sim, f)
    for k in range(450):
        q = q0.copy()
        if f.alive:
            q[0] += 1.0 if k % 2 else -1.0
        f = sim.step(q)
        rec.frame(sim, f)
    sim.power_off(0.1)
    for _ in range(200):
        rec.frame(sim, sim.step(q0))


def _quiet_random(rec: _Recorder) -> None:
    """ERS-7, noise and protocol off, random commands partly beyond the joint limits, a push
    from outside, and a reseeding reset with an explicit pose in the middle."""
    robot = load_robot('ers7')
    opts = SimOptions(noise=NoiseOptions(enabled=False), field=FieldOptions(enabled=False))
    sim = AiboSim(robot, seed=2, options=opts)
    q0 = standing_pose(robot)
    cmd_rng = np.random.default_rng(99)
    rec.frame(sim, sim.reset())
    for k in range(300):
        if k == 100:
            sim.push(0.4, 0.1)
        rec.frame(sim, sim.step(q0 + cmd_rng.normal(0.0, 0.6, 12)))
    rec.frame(sim, sim.reset(q0 + 0.05, x=-0.4, yaw=-2.0, seed=8))
    for k in range(200):
        rec.frame(sim, sim.step(_trot(q0, (k + 1) * 0.008, -0.2)))


def _ers210(rec: _Recorder) -> None:
    """ERS-210, noise on, trotting near the -y edge (the protocol fires sideways), then a
    reseeding reset and standing still."""
    robot = load_robot('ers210')
    sim = AiboSim(robot, seed=4)
    q0 = standing_pose(robot)
    rec.frame(sim, sim.reset(x=0.5, y=-0.95, yaw=-1.5707963))
    for k in range(1000):
        rec.frame(sim, sim.step(_trot(q0, (k + 1) * 0.008, 0.25)))
    rec.frame(sim, sim.reset(q0, seed=1))
    for _ in range(100):
        rec.frame(sim, sim.step(q0))


SCENARIOS: dict[str, Callable[[_Recorder], None]] = {
    'ers7_field_walk': _field_walk, 'ers7_fall': _fall, 'ers7_overload': _overload,
    'ers7_quiet_random': _quiet_random, 'ers210': _ers210,
}


def record(name: str) -> dict[str, Any]:
    """The digest of scenario ``name``."""
    rec = _Recorder()
    SCENARIOS[name](rec)
    return rec.digest()


def _mismatches(got: dict[str, Any], want: dict[str, Any]) -> Iterator[str]:
    for key in ('frames', 'phases', 'dead_frames'):
        if got[key] != want[key]:
            yield f'{key}: {got[key]!r} != {want[key]!r}'
    for i, (g, w) in enumerate(zip(got['blocks'], want['blocks'])):
        bad = sorted(k for k in set(g) | set(w) if g.get(k) != w.get(k))
        if bad:
            yield f'frames {i * BLOCK}..{(i + 1) * BLOCK - 1}: {", ".join(bad)}'


def _reference() -> dict[str, Any]:
    return json.loads(REFERENCE.read_text())


def test_reference_covers_every_path() -> None:
    """The recorded scenarios reach every protocol phase and a power-off."""
    ref = _reference()
    assert set(ref) == set(SCENARIOS)
    assert ref['ers7_field_walk']['phases'] == sorted(
        ['walk', 'press', 'lift', 'turn', 'lower', 'release'])
    assert 'lift' in ref['ers210']['phases']
    assert ref['ers7_overload']['dead_frames'] > 100


def test_stream_bit_identical_to_reference() -> None:
    """Every scenario reproduces the committed stream bit for bit."""
    ref = _reference()
    problems = [f'{name}: {m}' for name in SCENARIOS
                for m in _mismatches(record(name), ref[name])]
    assert not problems, '\n'.join(problems[:40])


if __name__ == '__main__':
    if sys.argv[1:] != ['--write']:
        sys.exit('usage: test_reference_stream.py --write   (records the current simulator)')
    REFERENCE.write_text(json.dumps({n: record(n) for n in SCENARIOS}, indent=1) + '\n')
    print(f'wrote {REFERENCE} ({REFERENCE.stat().st_size} bytes)')
