"""The pool of ROS_DOMAIN_IDs that the test suite and the benchmarks' own node graphs lease, one
lock file per id, so that two runs on this machine never share a domain."""
from __future__ import annotations

import contextlib
import fcntl
import os
from pathlib import Path
from typing import Iterator

LOCK_DIR = Path(os.environ.get('AIBO_GAIT_LOCK_DIR', '/tmp/aibo_gait_domains'))
DOMAIN_RANGE = range(110, 200)   # Fast DDS supports 0..232 on Linux; keep clear of 0 and users


@contextlib.contextmanager
def leased_domain() -> Iterator[int]:
    """A ROS_DOMAIN_ID no other process on this machine holds (a lock file per id), held
    until the block ends."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    start = os.getpid() % len(DOMAIN_RANGE)
    for k in range(len(DOMAIN_RANGE)):
        d = DOMAIN_RANGE[(start + k) % len(DOMAIN_RANGE)]
        fd = os.open(LOCK_DIR / f'{d}.lock', os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        try:
            yield d
        finally:
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_UN)
                os.close(fd)
        return
    raise RuntimeError(f'no free ROS_DOMAIN_ID in {DOMAIN_RANGE.start}..{DOMAIN_RANGE.stop - 1}')
