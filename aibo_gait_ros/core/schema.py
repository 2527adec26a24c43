"""The gait-parameter schema (``config/gait_parameters.yaml``) and gait files.

A *gait set* is one value per schema parameter, in the paper's units (mm, s, rad,
ratios). Everything that crosses a trust boundary — a YAML file, a ROS message, an
optimizer's candidate — goes through :func:`validate_gait`, which raises a
:class:`GaitParameterError` naming the parameter and the offending value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
import yaml

from aibo_gait_ros.core.errors import (
    GaitParameterError,
    file_error,
    load_yaml,
    shown,
    write_atomic,
)
from aibo_gait_ros.core.paths import config_dir

__all__ = [
    'GaitParameterError', 'GaitSchema', 'GaitSet', 'ParameterSpec', 'load_schema',
    'load_gait', 'save_gait', 'validate_gait', 'gait_from_array',
]


@dataclass(frozen=True)
class ParameterSpec:
    """One gait parameter: name, unit, bounds, eq. (9) mutation radius, meaning."""

    name: str
    unit: str
    lower: float
    upper: float
    radius: float
    meaning: str


@dataclass(frozen=True)
class GaitSchema:
    """The ordered list of gait parameters; arrays follow :attr:`names`' order."""

    specs: tuple[ParameterSpec, ...]
    body_shift_reference_mm: float
    source: str = ''

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.specs)

    @property
    def lower(self) -> np.ndarray:
        return np.array([s.lower for s in self.specs])

    @property
    def upper(self) -> np.ndarray:
        return np.array([s.upper for s in self.specs])

    @property
    def radius(self) -> np.ndarray:
        return np.array([s.radius for s in self.specs])

    @property
    def units(self) -> dict[str, str]:
        return {s.name: s.unit for s in self.specs}

    @property
    def meaning(self) -> dict[str, str]:
        return {s.name: s.meaning for s in self.specs}

    def index(self, name: str) -> int:
        return self.names.index(name)

    def spec(self, name: str) -> ParameterSpec:
        return self.specs[self.index(name)]

    def clip(self, genes: np.ndarray) -> np.ndarray:
        """Genes kept inside their bounds (paper section 3)."""
        return np.clip(np.asarray(genes, dtype=float), self.lower, self.upper)


@dataclass(frozen=True)
class GaitSet:
    """A validated parameter set with its id (a gait file's stem or a dispatch id)."""

    gait_id: str
    values: Mapping[str, float]
    robot: str | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)

    def as_array(self, schema: GaitSchema | None = None) -> np.ndarray:
        schema = schema or load_schema()
        return np.array([self.values[n] for n in schema.names], dtype=float)

    def __getitem__(self, name: str) -> float:
        return self.values[name]


def _parse_schema(data: Mapping[str, Any], source: str) -> GaitSchema:
    if not isinstance(data, Mapping) or not isinstance(data.get('parameters'), list):
        raise GaitParameterError(f'{source}: a schema needs a "parameters" list')
    try:
        specs = tuple(
            ParameterSpec(name=str(p['name']), unit=str(p['unit']), lower=float(p['lower']),
                          upper=float(p['upper']), radius=float(p['radius']),
                          meaning=str(p['meaning']))
            for p in data['parameters'])
        ref = float(data['body_shift_reference_mm'])
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        raise GaitParameterError(f'{source}: malformed schema entry ({shown(exc)})') from None
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        raise GaitParameterError(f'{source}: duplicate parameter names')
    for s in specs:
        if not (s.lower < s.upper) or not (0.0 < s.radius <= s.upper - s.lower):
            raise GaitParameterError(
                f'{source}: parameter {s.name!r} has inconsistent bounds/radius '
                f'[{s.lower}, {s.upper}] r={s.radius}')
    return GaitSchema(specs=specs, body_shift_reference_mm=ref, source=source)


@lru_cache(maxsize=8)
def _load_schema_cached(path: str) -> GaitSchema:
    return _parse_schema(load_yaml(path, GaitParameterError, 'gait-parameter schema'), path)


def load_schema(path: str | Path | None = None) -> GaitSchema:
    """The schema from ``config/gait_parameters.yaml`` (or ``path``)."""
    p = Path(path) if path is not None else config_dir() / 'gait_parameters.yaml'
    return _load_schema_cached(str(p))


def validate_gait(values: Mapping[str, Any], schema: GaitSchema | None = None, *,
                  source: str = 'gait') -> dict[str, float]:
    """Check one value per schema parameter, finite and inside bounds.

    Returns the values as floats in schema order. Raises :class:`GaitParameterError`
    whose message names the parameter and the offending value.
    """
    schema = schema or load_schema()
    if not isinstance(values, Mapping):
        raise GaitParameterError(f'{source}: expected a mapping of parameter names to values, '
                                 f'got {type(values).__name__}')
    unknown = [k for k in values if k not in schema.names]
    if unknown:
        raise GaitParameterError(f'{source}: unknown parameter {shown(unknown[0])} '
                                 f'(value {shown(values[unknown[0]])})')
    out: dict[str, float] = {}
    for spec in schema.specs:
        if spec.name not in values:
            raise GaitParameterError(f'{source}: missing parameter {spec.name!r}')
        raw = values[spec.name]
        if isinstance(raw, bool):
            raise GaitParameterError(f'{source}: parameter {spec.name!r} must be a number, '
                                     f'got {raw!r}')
        try:
            v = float(raw)
        except (TypeError, ValueError, OverflowError):
            raise GaitParameterError(f'{source}: parameter {spec.name!r} must be a number, '
                                     f'got {shown(raw)}') from None
        if not math.isfinite(v):
            raise GaitParameterError(f'{source}: parameter {spec.name!r} is not finite ({v})')
        if not (spec.lower <= v <= spec.upper):
            raise GaitParameterError(
                f'{source}: parameter {spec.name!r} = {v} {spec.unit} is outside '
                f'[{spec.lower}, {spec.upper}]')
        out[spec.name] = v
    return out


def gait_from_array(genes: Sequence[float] | np.ndarray, gait_id: str,
                    schema: GaitSchema | None = None, **kw: Any) -> GaitSet:
    """A validated :class:`GaitSet` from genes in schema order."""
    schema = schema or load_schema()
    genes = np.asarray(genes, dtype=float)
    if genes.shape != (len(schema.names),):
        raise GaitParameterError(
            f'{gait_id}: expected {len(schema.names)} genes, got shape {genes.shape}')
    values = validate_gait(dict(zip(schema.names, genes.tolist())), schema, source=gait_id)
    return GaitSet(gait_id=gait_id, values=values, **kw)


def load_gait(path: str | Path, schema: GaitSchema | None = None) -> GaitSet:
    """Load and validate a gait YAML file (the format :func:`save_gait` writes).

    The file holds ``parameters: {name: value}``, optionally ``gait_id`` and ``robot``;
    the gait id defaults to the file's stem (docs/design.md: "a gait loaded from a file
    reports the file's stem").
    """
    p = Path(path)
    data = load_yaml(p, GaitParameterError, 'gait file')
    if not isinstance(data, Mapping) or 'parameters' not in data:
        raise file_error(GaitParameterError, p, 'a gait file needs a "parameters" mapping')
    values = validate_gait(data['parameters'], schema, source=str(p))
    robot = data.get('robot')
    if robot is not None and not isinstance(robot, str):
        raise file_error(GaitParameterError, p, f'robot must be a robot name, got {shown(robot)}')
    meta = {k: v for k, v in data.items() if k not in ('parameters', 'gait_id', 'robot')}
    bad = [k for k in meta if not isinstance(k, str)]
    if bad:
        raise file_error(GaitParameterError, p, f'key {shown(bad[0])} is not a name')
    return GaitSet(gait_id=p.stem, values=values, robot=robot, metadata=meta)


def save_gait(gait: GaitSet, path: str | Path, *, comment: str = '',
              schema: GaitSchema | None = None) -> Path:
    """Write a gait file atomically, loadable by :func:`load_gait` and the walking engine."""
    schema = schema or load_schema()
    values = validate_gait(gait.values, schema, source=gait.gait_id)
    p = Path(path)
    lines = [f'# {line}' for line in comment.splitlines()] if comment else []
    doc: dict[str, Any] = {'gait_id': gait.gait_id}
    if gait.robot:
        doc['robot'] = gait.robot
    doc.update({k: v for k, v in gait.metadata.items()})
    doc['parameters'] = {n: float(values[n]) for n in schema.names}
    text = '\n'.join(lines + [yaml.safe_dump(doc, sort_keys=False)])
    write_atomic(p, text)
    return p
