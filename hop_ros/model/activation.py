"""Activation patterns: genes on a grid from the apex, linear interpolation, and the pattern file.

A pattern is a vector of genes a_i at t_i = i * grid_step after the apex (t = 0 at release); A(t)
interpolates linearly between them and holds the last gene after the grid (docs/model.md,
"Activation patterns").
"""

from __future__ import annotations

import math
import reprlib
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
# The grid a pattern may have [s]: from the simulator's default control period (a finer grid is
# sampled away there, and the analysis slows down faster than 1/grid_step: 0.1 ms took 30 s) to
# 4 points per 0.3 s stance.
GRID_STEP_RANGE = (0.001, 0.1)
# Genes a pattern may have: 2 s on the finest grid, longer than any cycle (the fall from a 1.5 m
# apex takes 0.32 s, a stance ends within 1 s, then the rise); later genes are never used.
MAX_GENES = 2001


@njit(cache=True, nogil=True)
def activation_at(genes, grid_step, t):
    """A(t) for genes on a grid of grid_step from t = 0 (linear, last gene held after the grid)."""
    n = genes.shape[0]
    if t <= 0.0:
        return genes[0]
    x = t / grid_step
    if x >= n - 1:   # compared as a float: a huge x must not overflow the integer below
        return genes[n - 1]
    i = int(math.floor(x))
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
    """One line naming the first field that is not what a pattern for a hopping cycle needs."""
    for key, value in (('fl', fl), ('fv', fv)):
        if not isinstance(value, str) or value not in LAWS:
            raise ModelInputError(f'{source}: {key}={_short(value)}: expected one of '
                                  f'{", ".join(LAWS)}')
    lo, hi = GRID_STEP_RANGE
    if not _finite_number(grid_step) or not lo <= grid_step <= hi:
        raise ModelInputError(f'{source}: grid_step={_short(grid_step)}: expected a value in '
                              f'[{lo}, {hi}] s')
    if not isinstance(activation, (list, tuple)):
        raise ModelInputError(f'{source}: activation={_short(activation)}: expected a list of '
                              f'2 ... {MAX_GENES} numbers in [0, 1]')
    if not 2 <= len(activation) <= MAX_GENES:
        raise ModelInputError(f'{source}: activation: {len(activation)} genes: expected 2 ... '
                              f'{MAX_GENES} ({(MAX_GENES - 1) * lo:g} s on the finest grid)')
    for i, a in enumerate(activation):
        if not _finite_number(a) or not 0.0 <= a <= 1.0:
            raise ModelInputError(f'{source}: activation[{i}]={_short(a)}: expected a number in '
                                  f'[0, 1]')
    lo, hi = RELEASE_RANGE
    if not _finite_number(release_height) or not lo <= release_height <= hi:
        raise ModelInputError(f'{source}: release_height={_short(release_height)}: expected a '
                              f'number in [{lo}, {hi}] m')


def _finite_number(x: Any) -> bool:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:   # an int beyond the float range
        return False


def _short(x: Any) -> str:
    """repr(x), cut to a length a one-line message can carry."""
    text = reprlib.repr(x)
    return text if len(text) <= 60 else text[:57] + '...'


def load_pattern(path: str | Path) -> Pattern:
    """Read and validate a pattern file; every problem is a one-line ModelInputError."""
    from hop_ros.safe_yaml import YamlFileError, load_file

    try:
        data = load_file(path, what='pattern file')
    except YamlFileError as exc:
        raise ModelInputError(str(exc)) from None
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
