"""Every file kind the package reads, and its command line, fuzzed (bench._fuzz_files): 1,000
seeded malformed or valid inputs per surface, each refused with a clear one-line message or
accepted as valid, none crashing a loader, running code or hanging."""
from __future__ import annotations

import random

import pytest

from aibo_gait_ros.bench._fuzz_files import SURFACES

#: the fast profile of docs/benchmarks.md's fuzzing: inputs per surface
N = 1000


@pytest.mark.parametrize('name', sorted(SURFACES))
def test_every_input_is_refused_clearly_or_accepted(name, tmp_path):
    """1,000 inputs (seed 0) of one surface: all tried, none failed; the counts are printed."""
    count = SURFACES[name](random.Random(0), N, tmp_path)
    print(count.as_dict())
    assert count.tried >= N
    assert count.failed == 0, count.failures
    assert count.rejected > 0 and count.tried == count.rejected + count.accepted


def test_a_surface_counts_a_crash_as_a_failure(tmp_path):
    """The judge can fail: a loader that raises something other than the package's error, one
    with a two-line message, and one that runs code are each counted as failures."""
    from aibo_gait_ros.bench._fuzz_files import MARKER, judge
    from aibo_gait_ros.bench._fuzzing import FuzzCount
    from aibo_gait_ros.core.errors import AiboGaitError
    count = FuzzCount('judge')
    marker = tmp_path / MARKER

    def crash():
        raise KeyError('x')

    def two_lines():
        raise AiboGaitError('line one\nline two')

    def runs_code():
        marker.write_text('')
    for call in (crash, two_lines, runs_code):
        judge(count, call, marker, call.__name__)
    judge(count, lambda: None, marker, 'fine')
    assert (count.failed, count.accepted) == (3, 1)
    assert [f.split(':')[0] for f in count.failures] == ['crash', 'two_lines', 'runs_code']
