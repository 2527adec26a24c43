"""The walking engine's gait queue and hold for the next gait (core.engine.handoff), without DDS."""
from __future__ import annotations

from aibo_gait_ros.core.engine.handoff import Handoff

S = 1_000_000_000          # one second of sim time in ns
FRAME = 8_000_000          # one 8 ms frame


def test_without_hold_every_frame_steps_and_gaits_take_over_at_their_stamp():
    """hold off (real-time mode, a gait file): may_step is always true; a gait waits in the queue
    until the frame stamped at its take-over stamp, a zero stamp takes over at once, in
    arrival order."""
    h: Handoff[str] = Handoff('start')
    assert all(h.may_step(k * FRAME) for k in range(1000))
    h.on_gait('a', 'a', 2 * S)
    h.on_gait('b', 'b', 0)
    assert h.due(S) == []                      # a blocks b: first in, first out
    assert h.due(2 * S) == ['a', 'b']
    assert h.pending == [] and h.latest_id == 'b'


def test_a_late_gait_is_reported_with_how_late_it_came():
    """A gait whose take-over stamp lies before the newest frame answered says by how much
    (that switch is not reproducible); one in time says nothing."""
    h: Handoff[str] = Handoff('start')
    h.due(3 * S)
    assert h.on_gait('x', 'x', 3 * S - 250_000_000) == 0.25
    assert h.on_gait('y', 'y', 4 * S) is None


def test_hold_stops_at_the_report_plus_handoff_until_the_next_gait_arrives():
    """hold on: after the current gait's report at T, frames before T + 1 s step, the frame at
    T + 1 s is held; the next gait releases it, and it takes over at that frame."""
    h: Handoff[str] = Handoff('g0', hold=True, handoff_ns=S)
    h.on_progress(10 * S)
    t = 10 * S
    h.on_report('g0', t)
    assert h.may_step(t + S - FRAME)
    assert not h.may_step(t + S)
    h.hold_frame('frame', t + S, steady_now=0.0)
    assert h.release() is None                 # nothing came yet
    h.on_gait('g1', 'g1', t + S)
    assert h.release() == 'frame' and h.held is None
    assert h.due(t + S) == ['g1']


def test_a_report_of_another_gait_does_not_hold():
    """Only the report of the gait walked now (the newest received) starts a hold."""
    h: Handoff[str] = Handoff('g0', hold=True, handoff_ns=S)
    h.on_progress(50 * S)
    h.on_report('old', 5 * S)
    assert h.hold_at is None and h.may_step(6 * S)


def test_frames_wait_for_the_assessors_progress():
    """hold on: no frame more than handoff_delay past the assessor's frontier is answered (a
    report computed late must not let the engine walk past the hand-off); the first frame
    sets the frontier; progress lets the held frame through."""
    h: Handoff[str] = Handoff('g0', hold=True, handoff_ns=S)
    assert h.may_step(10 * S)                  # the first frame: nothing can be reported yet
    assert h.may_step(11 * S) and not h.may_step(11 * S + FRAME)
    h.hold_frame('f', 11 * S + FRAME, steady_now=1.0)
    assert h.release() is None
    assert h.on_progress(10 * S + FRAME) is False
    assert h.release() == 'f'


def test_hold_timeouts_walk_on_and_progress_returns():
    """A hold lasts at most hold_timeout of steady time: without a next gait the engine walks
    on with the current one (and never holds for it again); without progress it stops waiting
    for the assessor until progress comes again."""
    h: Handoff[str] = Handoff('g0', hold=True, handoff_ns=S, hold_timeout=4.0)
    h.on_progress(10 * S)
    h.on_report('g0', 10 * S)
    h.hold_frame('f', 11 * S, steady_now=100.0)
    assert h.check_timeout(103.9) is None
    assert h.check_timeout(104.1) == 'gait'
    assert h.given_up == 'g0' and h.release() == 'f'
    h.on_report('g0', 12 * S)                  # given up on: no new hold for this gait
    assert h.hold_at is None
    h.hold_frame('g', 20 * S, steady_now=200.0)    # 10 s past the frontier
    assert h.check_timeout(204.5) == 'progress' and h.progress_lost
    assert h.release() == 'g'
    assert h.may_step(30 * S)                  # not waiting for the assessor now
    assert h.on_progress(19 * S) is True and not h.progress_lost
    assert not h.may_step(30 * S)


def test_the_gait_queue_is_bounded():
    """A flood of 1000 gaits keeps the newest max_pending (16) and counts what it dropped; the
    newest still takes over when its stamp comes (before, the queue grew by every gait)."""
    h = Handoff('a')
    for k in range(1000):
        h.on_gait(f'gait{k}', f'g{k}', (k + 1) * S)
    assert len(h.pending) == h.max_pending == 16 and h.dropped == 1000 - 16
    assert h.due(1000 * S)[-1] == 'gait999'
