"""Pause calls matched to the back-switch edges they answer (core.fitness.pause), without DDS."""
from __future__ import annotations

from aibo_gait_ros.core.fitness.pause import PauseMatcher


def test_an_edge_that_comes_first_is_claimed_by_its_call():
    """Edge first: the call claims the stamp of the oldest unclaimed edge of its direction."""
    m = PauseMatcher()
    assert m.on_edge(True, 23.94) is None
    assert m.claim(True) == 23.94
    assert m.claim(True) is None


def test_older_edges_of_the_other_direction_are_stale():
    """A release claimed after an unclaimed press drops that press."""
    m = PauseMatcher()
    m.on_edge(True, 1.0)
    m.on_edge(False, 2.0)
    assert m.claim(False) == 2.0
    assert m.claim(True) is None


def test_a_call_that_comes_first_waits_for_its_edge_or_expires():
    """Call first: it waits; the matching edge resolves it (its token back) and is not kept;
    an edge of the other direction does not; after edge_wait the call expires."""
    m = PauseMatcher(edge_wait=0.5)
    m.wait(True, 'call-1', steady_now=10.0)
    assert m.on_edge(False, 5.0) is None       # the other direction: kept for its own call
    assert m.on_edge(True, 6.0) == 'call-1'
    assert m.claim(False) == 5.0 and m.claim(True) is None   # the answered edge was not kept
    m.wait(False, 'call-2', steady_now=20.0)
    assert m.expired(20.4) == []
    assert m.expired(20.5) == [(False, 'call-2')]
    assert not m.waiting


def test_unclaimed_edges_are_bounded():
    """A stream of edges nobody calls for keeps only the newest ``keep``."""
    m = PauseMatcher(keep=16)
    for k in range(1000):
        m.on_edge(k % 2 == 0, float(k))
    assert len(m.edges) == 16 and m.edges[0] == (True, 984.0)   # edges 984..999


def test_an_unconfirmed_press_expires_and_a_confirmed_one_does_not():
    """A press that took effect without an edge expires after ``unconfirmed`` s (once); an
    edge to pressed confirms it; a release ends it; ``unconfirmed`` 0 never expires."""
    m = PauseMatcher(unconfirmed=2.0)
    m.applied(True, None, 10.0)
    assert not m.press_expired(11.9)
    assert m.press_expired(12.0) and not m.press_expired(13.0)
    m.applied(True, None, 20.0)
    m.on_edge(True, 5.0)                      # the switch really is pressed
    assert not m.press_expired(100.0)
    m.applied(True, None, 30.0)
    m.applied(False, None, 31.0)              # released
    assert not m.press_expired(100.0)
    m.applied(True, 7.0, 40.0)                # with its edge's stamp: confirmed
    assert not m.press_expired(100.0)
    never = PauseMatcher(unconfirmed=0.0)
    never.applied(True, None, 0.0)
    assert not never.press_expired(1e9)
