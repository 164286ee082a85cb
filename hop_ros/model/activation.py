"""Activation patterns: genes on a grid from the apex, linear interpolation, and the pattern file.

A pattern is a vector of genes a_i at t_i = i * grid_step after the apex (t = 0 at release); A(t)
interpolates linearly between them and holds the last gene after the grid (docs/model.md,
"Activation patterns").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from hop_ros.model.errors import ModelInputError
from hop_ros.model.muscle import LAWS

GRID_STEP = 0.025                       # [s], the paper's 25 ms
LEVELS = (0.0, 0.25, 0.5, 0.75, 1.0)    # the paper's five activation states
N_GENES = 32                            # covers 0 ... 0.775 s, longer than any useful cycle
RELEASE_RANGE = (1.0, 1.5)              # release heights a pattern file may name [m]


@njit(cache=True, nogil=True)
def activation_at(genes, grid_step, t):
    """A(t) for genes on a grid of grid_step from t = 0 (linear, last gene held after the grid)."""
    n = genes.shape[0]
    if t <= 0.0:
        return genes[0]
    x = t / grid_step
    i = int(math.floor(x))
    if i >= n - 1:
        return genes[n - 1]
    f = x - i
    return genes[i] * (1.0 - f) + genes[i + 1] * f


@dataclass(frozen=True)
class Pattern:
    """An activation pattern for model M[fl, fv], with where it came from."""

    fl: str
    fv: str
    activation: tuple[float, ...]
    grid_step: float = GRID_STEP
    release_height: float = 1.05
    provenance: dict[str, Any] = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        validate_pattern_fields(self.fl, self.fv, self.activation, self.grid_step,
                                self.release_height, source='pattern')

    @property
    def genes(self) -> np.ndarray:
        return np.asarray(self.activation, dtype=np.float64)

    def at(self, t: float) -> float:
        return float(activation_at(self.genes, self.grid_step, float(t)))

    def to_dict(self) -> dict[str, Any]:
        return {'fl': self.fl, 'fv': self.fv, 'grid_step': self.grid_step,
                'activation': [float(a) for a in self.activation],
                'release_height': float(self.release_height),
                'provenance': dict(self.provenance)}


def validate_pattern_fields(fl: Any, fv: Any, activation: Any, grid_step: Any,
                            release_height: Any, source: str) -> None:
    for key, value in (('fl', fl), ('fv', fv)):
        if value not in LAWS:
            raise ModelInputError(f'{source}: {key}={value!r}: expected one of {", ".join(LAWS)}')
    if not _finite_number(grid_step) or not 0.0 < grid_step <= 1.0:
        raise ModelInputError(f'{source}: grid_step={grid_step!r}: expected a number in (0, 1] s')
    if not isinstance(activation, (list, tuple)) or len(activation) < 2:
        raise ModelInputError(f'{source}: activation={_short(activation)}: expected a list of at '
                              f'least 2 numbers in [0, 1]')
    for i, a in enumerate(activation):
        if not _finite_number(a) or not 0.0 <= a <= 1.0:
            raise ModelInputError(f'{source}: activation[{i}]={a!r}: expected a number in [0, 1]')
    lo, hi = RELEASE_RANGE
    if not _finite_number(release_height) or not lo <= release_height <= hi:
        raise ModelInputError(f'{source}: release_height={release_height!r}: expected a number '
                              f'in [{lo}, {hi}] m')


def _finite_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _short(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + '...'


def load_pattern(path: str | Path) -> Pattern:
    """Read and validate a pattern file; every problem is a one-line ModelInputError."""
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ModelInputError(f'{path}: cannot read pattern file ({exc.strerror})') from None
    except UnicodeDecodeError:
        raise ModelInputError(f'{path}: not a text file (expected a YAML pattern)') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ModelInputError(f'{path}: not valid YAML ({exc.__class__.__name__})') from None
    if not isinstance(data, dict):
        raise ModelInputError(f'{path}: expected a mapping with keys fl, fv, grid_step, '
                              f'activation, release_height')
    missing = [k for k in ('fl', 'fv', 'grid_step', 'activation', 'release_height')
               if k not in data]
    if missing:
        raise ModelInputError(f'{path}: missing key(s) {", ".join(missing)}')
    activation = data['activation']
    if isinstance(activation, list):
        activation = tuple(float(a) if _finite_number(a) else a for a in activation)
    validate_pattern_fields(data['fl'], data['fv'], activation, data['grid_step'],
                            data['release_height'], source=str(path))
    provenance = data.get('provenance') or {}
    if not isinstance(provenance, dict):
        raise ModelInputError(f'{path}: provenance={_short(provenance)}: expected a mapping')
    return Pattern(fl=data['fl'], fv=data['fv'], activation=activation,
                   grid_step=float(data['grid_step']),
                   release_height=float(data['release_height']), provenance=provenance)


def save_pattern(pattern: Pattern, path: str | Path) -> Path:
    """Write a pattern file atomically (a crash never leaves half a file)."""
    import yaml

    from hop_ros.files import atomic_write_text

    header = (f'# Activation pattern for M[{pattern.fl},{pattern.fv}]: genes on a '
              f'{pattern.grid_step * 1000:g} ms grid from the apex, linearly interpolated.\n')
    return atomic_write_text(path, header + yaml.safe_dump(pattern.to_dict(), sort_keys=False,
                                                           default_flow_style=None))


def constant_pattern(fl: str, fv: str, level: float = 1.0, n_genes: int = N_GENES,
                     release_height: float = 1.05) -> Pattern:
    return Pattern(fl=fl, fv=fv, activation=(float(level),) * n_genes,
                   release_height=release_height, provenance={'kind': f'constant {level:g}'})
