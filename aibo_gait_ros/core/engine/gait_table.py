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

``gait`` names a file in ``config/gaits/`` (or an absolute path); ``overrides`` replace some of
its parameters (schema names only); ``prior`` (default 1) weighs the entry. The reference speeds
lie in [0.001, 100] and ``sharpness`` in [0, 100]; an unknown key, a zero reference, a zero
direction or an override the schema does not know is a one-line error naming the file.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from aibo_gait_ros.core.errors import (
    GaitParameterError,
    file_error,
    load_yaml,
    number,
    shown,
)
from aibo_gait_ros.core.paths import config_dir
from aibo_gait_ros.core.schema import (
    GaitSet,
    gait_from_array,
    load_gait,
    load_schema,
    validate_gait,
)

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


#: the keys of a table file and of one of its entries
TABLE_KEYS = ('table_id', 'robot', 'reference', 'sharpness', 'entries')
ENTRY_KEYS = ('name', 'direction', 'gait', 'overrides', 'prior')
#: the reference speeds' range (m/s, m/s, rad/s): a request is divided by them
REFERENCE_RANGE = (1e-3, 100.0)
#: the sharpness κ's range: exp(κ · s·d̂) stays finite for |s·d̂| <= 1
SHARPNESS_RANGE = (0.0, 100.0)


def _unknown(keys: Any, known: tuple[str, ...], where: str, source: Path) -> None:
    extra = [k for k in keys if k not in known]
    if extra:
        raise file_error(GaitParameterError, source, f'{where}unknown key {shown(extra[0])} '
                                                     f'(known: {", ".join(known)})')


def _number(value: Any, what: str, low: float, high: float, source: Path) -> float:
    try:
        v = number(value, what)
    except ValueError as exc:
        raise file_error(GaitParameterError, source, str(exc)) from None
    if not low <= v <= high:
        raise file_error(GaitParameterError, source, f'{what} must be in [{low:g}, {high:g}], '
                                                     f'got {v:g}')
    return v


def _entry(raw: Any, k: int, base_dir: Path, source: Path) -> TableEntry:
    if not isinstance(raw, Mapping):
        raise file_error(GaitParameterError, source, f'entry {k} must be a mapping, got '
                                                     f'{shown(raw)}')
    where = f'entry {k}: '
    _unknown(raw, ENTRY_KEYS, where, source)
    for key in ('name', 'direction', 'gait'):
        if key not in raw:
            raise file_error(GaitParameterError, source, f'{where}needs {key!r}')
    name, gait_name = raw['name'], raw['gait']
    if not isinstance(name, str) or not isinstance(gait_name, str) or not gait_name:
        raise file_error(GaitParameterError, source, f'{where}name and gait must be strings')
    where = f'entry {name!r}: ' if name.isprintable() else where
    d = raw['direction']
    if not isinstance(d, list) or len(d) != 3:
        raise file_error(GaitParameterError, source, f'{where}direction must be [x, y, theta], '
                                                     f'got {shown(d)}')
    direction = np.array([_number(v, f'{where}direction', -1e6, 1e6, source) for v in d])
    if not float(np.linalg.norm(direction)) > 0.0:     # (5e-324 has no length either)
        raise file_error(GaitParameterError, source, f'{where}needs a non-zero direction '
                                                     f'(x, y, theta)')
    prior = _number(raw.get('prior', 1.0), f'{where}prior', 1e-6, 1e6, source)
    try:
        gait = load_gait(base_dir / gait_name)
    except GaitParameterError as exc:     # the table names the file first (its path is long)
        raise file_error(GaitParameterError, source, f'{where}gait {shown(gait_name, 40)}: '
                                                     f'{exc}') from None
    overrides = raw.get('overrides') or {}
    if not isinstance(overrides, Mapping):
        raise file_error(GaitParameterError, source, f'{where}overrides must be a mapping of '
                                                     f'parameter names to values')
    if overrides:
        schema = load_schema()
        _unknown(overrides, schema.names, f'{where}overrides: ', source)
        values = {**gait.values, **overrides}
        checked = validate_gait(values, schema, source=f'{source}: {where}overrides')
        gait = gait_from_array([checked[n] for n in schema.names], f'{gait.gait_id}+{name}')
    return TableEntry(name=name, gait=gait, direction=direction, prior=prior)


def load_gait_table(path: str | Path | None = None) -> GaitTable:
    """Read a gait table file (default ``config/gait_tables/ers7_default.yaml``); a file that
    does not fit the format (module docstring) is a one-line :class:`GaitParameterError`."""
    p = Path(path) if path is not None else config_dir() / 'gait_tables' / 'ers7_default.yaml'
    data = load_yaml(p, GaitParameterError, 'gait table')
    if not isinstance(data, Mapping) or not isinstance(data.get('entries'), list) \
            or not data['entries']:
        raise file_error(GaitParameterError, p, 'a gait table needs a non-empty "entries" list')
    _unknown(data, TABLE_KEYS, '', p)
    gait_dir = config_dir() / 'gaits'
    entries = [_entry(e, k, gait_dir, p) for k, e in enumerate(data['entries'], 1)]
    ref = data.get('reference', {})
    if not isinstance(ref, Mapping):
        raise file_error(GaitParameterError, p, 'reference must map x, y, theta to speeds')
    _unknown(ref, ('x', 'y', 'theta'), 'reference: ', p)
    reference = tuple(_number(ref.get(a, dflt), f'reference {a}', *REFERENCE_RANGE, p)
                      for a, dflt in (('x', 0.3), ('y', 0.15), ('theta', 1.5)))
    table_id = data.get('table_id', p.stem)
    if not isinstance(table_id, str) or not table_id:
        raise file_error(GaitParameterError, p, f'table_id must be a name, got {shown(table_id)}')
    return GaitTable(table_id, entries, reference=reference,  # type: ignore[arg-type]
                     sharpness=_number(data.get('sharpness', 4.0), 'sharpness',
                                       *SHARPNESS_RANGE, p))
