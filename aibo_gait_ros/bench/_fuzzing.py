"""What every fuzzing surface reports: inputs tried, how each was answered, the first failures.

A surface is a function ``fuzz(rng: random.Random, n: int, workdir: Path) -> FuzzCount`` that
makes ``n`` malformed (or randomly valid) inputs for one way into the package (a topic, the
pause service, a kind of file, the command line), hands each to the real code, and counts:

- ``rejected``: refused with a clear message (one line naming what is wrong), nothing else changed;
- ``accepted``: valid by chance and taken as valid input;
- ``failures``: anything else (a traceback, a crash, a hang, an unclear message, a lost
  evaluation), the first few kept verbatim for the report.

The suite runs every surface with a fast profile (``n`` = 1,000) and requires no failure;
``aibo-gait bench fuzz`` runs them with a long one.
"""
from __future__ import annotations

import random
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

KEEP_FAILURES = 5


@dataclass
class FuzzCount:
    surface: str
    tried: int = 0
    rejected: int = 0
    accepted: int = 0
    failures: list[str] = field(default_factory=list)
    failed: int = 0

    def reject(self) -> None:
        self.tried += 1
        self.rejected += 1

    def accept(self) -> None:
        self.tried += 1
        self.accepted += 1

    def fail(self, what: str) -> None:
        self.tried += 1
        self.failed += 1
        if len(self.failures) < KEEP_FAILURES:
            self.failures.append(what)

    def as_dict(self) -> dict[str, object]:
        return {'surface': self.surface, 'tried': self.tried, 'rejected': self.rejected,
                'accepted': self.accepted, 'failed': self.failed, 'failures': self.failures}


Surface = Callable[[random.Random, int, Path], FuzzCount]


def clear_message(text: str) -> bool:
    """A one-line reason a user can act on: no traceback, not empty, not a repr dump."""
    line = text.strip()
    return bool(line) and '\n' not in line and 'Traceback' not in line and len(line) <= 400
