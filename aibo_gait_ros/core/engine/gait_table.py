"""A gait table: several parameter sets, each for a range of motion directions, interpolated.

Beyond the paper (its "future work", section 5): each entry holds a gait and the direction of
motion it was made for, ``(x, y, θ)`` in units of the table's reference speeds. For a request r
the table forms s = (x/vx_ref, y/vy_ref, θ/ω_ref), clipped to unit length, and blends the
entries' genes with softmax weights ``w_k ∝ exp(κ · s·d̂_k)`` (d̂_k the entry's unit direction).
The weights are a smooth function of the request, so changing direction changes the gait
continuously; at standstill all entries count equally weighted by nothing but their priors
(``prior``, default 1). A convex combination of in-bound genes is in bounds, so every blended
set is valid. The engine takes the blended set over at its next step start.

File format (``config/gait_tables/*.yaml``)::

    table_id: ers7_default
    robot: ers7
    reference: {x: 0.3, y: 0.15, theta: 1.5}   # m/s, m/s, rad/s
    sharpness: 4.0
    entries:
      - {name: forward, direction: [1, 0, 0], gait: ers7_initial.yaml, overrides: {...}}
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from aibo_gait_ros.core.errors import GaitParameterError
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.schema import GaitSet, gait_from_array, load_gait, load_schema

__all__ = ['GaitTable', 'TableEntry', 'load_gait_table']


@dataclass(frozen=True)
class TableEntry:
    """One gait of the table and the unit direction (x, y, θ) of motion it is for."""

    name: str
    gait: GaitSet
    direction: np.ndarray
    prior: float = 1.0


class GaitTable:
    """Gait sets interpolated by the requested direction (see module docstring)."""

    def __init__(self, table_id: str, entries: Sequence[TableEntry], *,
                 reference: tuple[float, float, float] = (0.3, 0.15, 1.5),
                 sharpness: float = 4.0) -> None:
        if not entries:
            raise GaitParameterError(f'{table_id}: a gait table needs at least one entry')
        self.table_id = table_id
        self.entries = tuple(entries)
        self.reference = tuple(float(v) for v in reference)
        self.sharpness = float(sharpness)
        schema = load_schema()
        self._genes = np.stack([e.gait.as_array(schema) for e in self.entries])
        dirs = []
        for e in self.entries:
            d = np.asarray(e.direction, dtype=float)
            n = float(np.linalg.norm(d))
            if d.shape != (3,) or n == 0.0:
                raise GaitParameterError(f'{table_id}: entry {e.name!r} needs a non-zero '
                                         f'direction (x, y, theta), got {e.direction!r}')
            dirs.append(d / n)
        self._dirs = np.stack(dirs)
        self._priors = np.array([e.prior for e in self.entries], dtype=float)

    def weights(self, request: Sequence[float]) -> np.ndarray:
        """(n,) blend weights (sum 1) for a request (x m/s, y m/s, θ rad/s)."""
        s = np.array([float(request[i]) / self.reference[i] for i in range(3)])
        n = float(np.linalg.norm(s))
        if n > 1.0:
            s /= n
        z = self.sharpness * (self._dirs @ s)
        w = self._priors * np.exp(z - z.max())
        return w / w.sum()

    def genes_for(self, request: Sequence[float]) -> np.ndarray:
        """The blended genes (schema order) for a request."""
        return self.weights(request) @ self._genes

    def gait_for(self, request: Sequence[float]) -> GaitSet:
        """The blended, validated :class:`GaitSet` for a request; id ``<table_id>``."""
        genes = np.clip(self.genes_for(request), load_schema().lower, load_schema().upper)
        return gait_from_array(genes, self.table_id)


def _entry(raw: Mapping[str, Any], base_dir: Path, source: str) -> TableEntry:
    try:
        name = str(raw['name'])
        gait_path = base_dir / str(raw['gait'])
        direction = np.array([float(v) for v in raw['direction']])
    except (KeyError, TypeError, ValueError) as exc:
        raise GaitParameterError(f'{source}: malformed entry ({exc!r})') from None
    gait = load_gait(gait_path)
    overrides = raw.get('overrides') or {}
    if overrides:
        values = dict(gait.values)
        values.update({str(k): float(v) for k, v in overrides.items()})
        gait = gait_from_array([values[n] for n in load_schema().names], f'{gait.gait_id}+{name}')
    return TableEntry(name=name, gait=gait, direction=direction,
                      prior=float(raw.get('prior', 1.0)))


def load_gait_table(path: str | Path | None = None) -> GaitTable:
    """Read a gait table file (default ``config/gait_tables/ers7_default.yaml``)."""
    p = Path(path) if path is not None else config_dir() / 'gait_tables' / 'ers7_default.yaml'
    try:
        data = yaml.safe_load(p.read_text(encoding='utf-8'))
    except OSError as exc:
        raise GaitParameterError(f'{p}: cannot read gait table ({exc.strerror})') from None
    if not isinstance(data, Mapping) or 'entries' not in data:
        raise GaitParameterError(f'{p}: a gait table needs "entries"')
    gait_dir = config_dir() / 'gaits'
    entries = [_entry(e, gait_dir, str(p)) for e in data['entries']]
    ref = data.get('reference', {})
    reference = (float(ref.get('x', 0.3)), float(ref.get('y', 0.15)), float(ref.get('theta', 1.5)))
    return GaitTable(str(data.get('table_id', p.stem)), entries, reference=reference,
                     sharpness=float(data.get('sharpness', 4.0)))
