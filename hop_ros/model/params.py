"""Table 1 of the paper as a frozen dataclass, the paper's ambiguities as named options, and YAML
loading with overrides."""

from __future__ import annotations

import dataclasses
import math
import reprlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from hop_ros.model.errors import ModelInputError

# The three readings of the Hill force-length width (docs/model.md, "Ambiguities").
FL_HILL_WIDTHS = ('touchdown_0.8', 'literal', 'w_absolute')
# What the fitness calls "height" (docs/model.md, "Ambiguities"): apex y1, or hop y1 - L0.
FITNESS_HEIGHTS = ('apex', 'hop')


@dataclass(frozen=True)
class Params:
    """Model parameters (Table 1, SI units) and the named choices for the paper's ambiguities.

    Defaults reproduce the published tables: ``fl_hill_width='touchdown_0.8'`` scales the Hill
    force-length width so that Fl(L0) = 0.8, as the text says; ``fitness_height='apex'`` uses
    H = y1 in P = H * w(T), as every published P does.
    """

    L0: float = 1.0          # leg rest length [m]
    m: float = 80.0          # body mass [kg]
    g: float = 10.0          # gravitational acceleration [m/s^2]
    Fmax: float = 2500.0     # maximum isometric force [N]
    Lopt: float = 0.9        # optimal muscle length [m]
    w: float = 0.45          # width of the Hill force-length relation
    c: float = -29.96        # curvature of the Hill force-length relation
    vmax: float = -3.5       # maximum contraction velocity [m/s] (negative: pushing element)
    K: float = 1.5           # Hill force-velocity curvature constant
    N: float = 1.5           # eccentric force enhancement
    k: float = 10.0          # linear force-length slope [1/m]
    mu: float = 0.25         # linear force-velocity slope [s/m]
    fl_hill_width: str = 'touchdown_0.8'
    fitness_height: str = 'apex'
    ground_clamp: bool = True  # the leg cannot pull the ground: ground force = max(Fm, 0)

    def __post_init__(self) -> None:
        positive = ('L0', 'm', 'g', 'Fmax', 'Lopt', 'w', 'K', 'N', 'k', 'mu')
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ModelInputError(f'parameter {name}={value!r}: expected a finite number > 0')
        for name, sign in (('c', -1), ('vmax', -1)):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value < 0):
                raise ModelInputError(f'parameter {name}={value!r}: expected a finite number < 0')
        if not self.Lopt < self.L0:
            raise ModelInputError(f'parameter Lopt={self.Lopt!r}: expected Lopt < L0={self.L0!r}')
        if self.fl_hill_width not in FL_HILL_WIDTHS:
            raise ModelInputError(f'fl_hill_width={_short(self.fl_hill_width)}: expected one of '
                                  f'{", ".join(FL_HILL_WIDTHS)}')
        if self.fitness_height not in FITNESS_HEIGHTS:
            raise ModelInputError(f'fitness_height={_short(self.fitness_height)}: expected one of '
                                  f'{", ".join(FITNESS_HEIGHTS)}')

    @property
    def hill_width(self) -> float:
        """The absolute width wl [m] in Fl = exp(c |(L - Lopt)/wl|^3) for the chosen reading."""
        if self.fl_hill_width == 'literal':
            return self.Lopt * self.w
        if self.fl_hill_width == 'w_absolute':
            return self.w
        return (self.L0 - self.Lopt) / (math.log(0.8) / self.c) ** (1.0 / 3.0)

    def replace(self, **changes: Any) -> 'Params':
        return dataclasses.replace(self, **changes)

    def as_array(self) -> np.ndarray:
        """The flat float vector the compiled kernels take (order: see ``ARRAY_FIELDS``)."""
        return np.array([self.L0, self.m, self.g, self.Fmax, self.Lopt, self.hill_width, self.c,
                         self.vmax, self.K, self.N, self.k, self.mu,
                         1.0 if self.ground_clamp else 0.0], dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)


# Index of each entry of Params.as_array(); the kernels in muscle.py/hopper.py use these.
ARRAY_FIELDS = ('L0', 'm', 'g', 'Fmax', 'Lopt', 'hill_width', 'c', 'vmax', 'K', 'N', 'k', 'mu',
                'ground_clamp')

_FIELDS = {f.name: f for f in dataclasses.fields(Params)}


def params_from_mapping(values: Mapping[str, Any], base: Params | None = None,
                        source: str = 'parameters') -> Params:
    """Params from a mapping (e.g. parsed YAML); unknown keys are an error naming them."""
    unknown = sorted((k for k in values if k not in _FIELDS), key=repr)
    if unknown:
        names = ', '.join(_short(k) for k in unknown[:5]) + (', ...' if len(unknown) > 5 else '')
        raise ModelInputError(f'{source}: unknown parameter(s) {names}; expected some of '
                              f'{", ".join(_FIELDS)}')
    changes: dict[str, Any] = {}
    for key, value in values.items():
        expected = _FIELDS[key].type
        if expected in ('float', float):
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ModelInputError(f'{source}: {key}={_short(value)}: expected a number')
            try:
                value = float(value)
            except OverflowError:   # an int beyond the float range
                raise ModelInputError(f'{source}: {key}={_short(value)}: expected a finite '
                                      f'number') from None
        elif expected in ('bool', bool):
            if not isinstance(value, bool):
                raise ModelInputError(f'{source}: {key}={_short(value)}: expected true or false')
        elif expected in ('str', str) and not isinstance(value, str):
            raise ModelInputError(f'{source}: {key}={_short(value)}: expected a string')
        changes[key] = value
    try:
        return dataclasses.replace(base or Params(), **changes)
    except ModelInputError as exc:   # a value out of range, or inconsistent with another
        raise ModelInputError(f'{source}: {exc}') from None


def _short(x: Any) -> str:
    """repr(x), cut to a length a one-line message can carry."""
    text = reprlib.repr(x)
    return text if len(text) <= 60 else text[:57] + '...'


def load_params(path: str | Path | None = None, **overrides: Any) -> Params:
    """Params from a YAML file (a mapping, optionally under a top-level ``params:`` key).

    Without a path the package's ``config/params.yaml`` is read; ``overrides`` win over the file.
    """
    from hop_ros.paths import config_dir
    from hop_ros.safe_yaml import YamlFileError, load_file

    path = Path(path) if path is not None else config_dir() / 'params.yaml'
    try:
        data = load_file(path, what='parameter file')
    except YamlFileError as exc:
        raise ModelInputError(str(exc)) from None
    if data is None:
        data = {}
    if isinstance(data, dict) and 'params' in data:
        data = data['params']
    if not isinstance(data, dict):
        raise ModelInputError(f'{path}: expected a mapping of parameter names to values')
    params = params_from_mapping(data, source=str(path))
    return params_from_mapping(overrides, base=params, source='overrides') if overrides else params
