"""Ground-truth speed per evaluated gait (evaluation only: learning never sees it).

Fed every frame (or a batch of frames) with the robot's true body twist, the active gait id
(from ``step_phase``) and the back switch. A gait's speed is the mean true twist over the frames in which it was
active, excluding the first ``transition`` s after it took over and ``transition`` s after
every release of the back switch (the same time the fitness assessor ignores), and the frames
while the switch is pressed (the robot is in the air).
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

#: the columns of ground_truth.csv
TRUTH_FIELDS = ('robot', 'gait_id', 'truth_x', 'truth_y', 'truth_theta', 'frames', 'start', 'end')


@dataclass(frozen=True)
class TruthRecord:
    gait_id: str
    speed: tuple[float, float, float]   # mean (vx, vy, wz), m/s, m/s, rad/s, body heading
    frames: int
    start: float                        # s, sim time the gait took over
    end: float


class TruthSpeed:
    """Accumulates one robot's ground-truth twist per gait id."""

    def __init__(self, transition: float = 2.0) -> None:
        self.transition = transition
        self._gait: str | None = None
        self._start = 0.0
        self._last = 0.0
        self._quiet_from = 0.0
        self._sum = np.zeros(3)
        self._n = 0
        self._pressed = False

    def switch(self, stamp: float, pressed: bool) -> None:
        if self._pressed and not pressed:
            self._quiet_from = stamp + self.transition
        self._pressed = pressed

    def frame(self, stamp: float, gait_id: str, twist: np.ndarray) -> TruthRecord | None:
        """Add a frame; returns the finished record of the previous gait on a change."""
        done = None
        if gait_id != self._gait:
            done = self.flush()
            self._gait, self._start = gait_id, stamp
            self._quiet_from = stamp + self.transition
            self._sum, self._n = np.zeros(3), 0
        self._last = stamp
        if not self._pressed and stamp >= self._quiet_from:
            self._sum += np.asarray(twist, dtype=float)
            self._n += 1
        return done

    def frames(self, stamps: np.ndarray, gait_ids: Sequence[str], twists: np.ndarray,
               pressed: np.ndarray) -> list[TruthRecord]:
        """A batch of consecutive frames: stamps (n,) s, the active gait ids, the true twists
        (n, 3) and the back switch (n,); the records finished by it. Summed with numpy over
        each stretch of one gait and one switch state (the same frames :meth:`frame` and
        :meth:`switch` would count)."""
        t = np.asarray(stamps, dtype=float)
        tw = np.asarray(twists, dtype=float)
        sw = np.asarray(pressed, dtype=bool)
        done: list[TruthRecord] = []
        n = len(t)
        # stretch boundaries: a gait change or a switch change
        cuts = [0] + [k for k in range(1, n) if gait_ids[k] != gait_ids[k - 1]
                      or sw[k] != sw[k - 1]] + [n]
        for a, b in zip(cuts, cuts[1:]):
            self.switch(float(t[a]), bool(sw[a]))
            if gait_ids[a] != self._gait:
                rec = self.flush()
                if rec is not None:
                    done.append(rec)
                self._gait, self._start = gait_ids[a], float(t[a])
                self._quiet_from = float(t[a]) + self.transition
                self._sum, self._n = np.zeros(3), 0
            self._last = float(t[b - 1])
            if not self._pressed:
                keep = t[a:b] >= self._quiet_from
                self._sum += tw[a:b][keep].sum(axis=0)
                self._n += int(np.count_nonzero(keep))
        return done

    def flush(self) -> TruthRecord | None:
        if self._gait is None:
            return None
        mean = self._sum / self._n if self._n else np.full(3, np.nan)
        rec = TruthRecord(self._gait, (float(mean[0]), float(mean[1]), float(mean[2])),
                          self._n, self._start, self._last)
        self._gait = None
        return rec


def read_truth(path: Path) -> dict[str, dict[str, float]]:
    """ground_truth.csv (the learn monitor's) as {gait_id: {'x', 'y', 'theta', 'frames', 'start',
    'end'}}: the mean true twist of each gait and the sim time it walked (s)."""
    out: dict[str, dict[str, float]] = {}
    if not path.is_file():
        return out
    with open(path, newline='') as f:
        for row in csv.DictReader(f):
            out[row['gait_id']] = {'x': float(row['truth_x']), 'y': float(row['truth_y']),
                                   'theta': float(row['truth_theta']),
                                   'frames': float(row['frames']),
                                   'start': float(row['start']), 'end': float(row['end'])}
    return out
