"""The muscle law F = A * Fl(L) * Fv(v) * Fmax of an inverse (pushing) Hill-type element.

The scalar kernels are compiled with numba and are the single implementation used everywhere: the
batched cycle integrator and the GA call them from compiled code, the actuator node calls
:func:`muscle_force` from Python (about a microsecond a call).

Signs (docs/model.md, "The muscle"): L = min(y, L0) is the leg length, v = dy/dt its rate;
v > 0 is extension (concentric), v < 0 compression (eccentric).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hop_ros.model.errors import ModelInputError
from hop_ros.model.params import Params

LAWS = ('constant', 'linear', 'hill')
CONSTANT, LINEAR, HILL = 0, 1, 2
# The nine models M[Fl,Fv] in the paper's order, and the six whose Fv is not constant (those
# with an optimal pattern of their own).
MODELS = tuple((fl, fv) for fl in LAWS for fv in LAWS)
SIX = tuple((fl, fv) for fl, fv in MODELS if fv != 'constant')


def model_key(fl: str, fv: str) -> str:
    """A model's name in tables and summaries: 'M[hill,hill]'."""
    return f'M[{fl},{fv}]'


def table_key(fl: str, fv: str) -> str:
    """A model's key in a reproduction's tables and patterns: 'hill,hill'."""
    return f'{fl},{fv}'

# Indices into Params.as_array() (kept literal for the compiler).
_L0, _M, _G, _FMAX, _LOPT, _WL, _C, _VMAX, _K, _N, _KLIN, _MU, _CLAMP = range(13)


def law_code(name: str, what: str = 'law') -> int:
    """The integer code of a law name; unknown names are an error listing the choices."""
    try:
        return LAWS.index(name)
    except (ValueError, TypeError):
        raise ModelInputError(f'{what}={name!r}: expected one of {", ".join(LAWS)}') from None


def model_codes(fl: str, fv: str) -> tuple[int, int]:
    return law_code(fl, 'fl'), law_code(fv, 'fv')


@njit(cache=True, nogil=True)
def fl_value(code, L, p):
    """Force-length factor at leg length L [m]."""
    if code == CONSTANT:
        return 1.0
    if code == LINEAR:
        return p[_KLIN] * (p[_L0] - L)
    x = abs((L - p[_LOPT]) / p[_WL])
    return math.exp(p[_C] * x * x * x)


@njit(cache=True, nogil=True)
def fv_value(code, v, p):
    """Force-velocity factor at leg length rate v [m/s]."""
    if code == CONSTANT:
        return 1.0
    if code == LINEAR:
        return 1.0 - p[_MU] * v
    vmax = p[_VMAX]
    K = p[_K]
    if v > 0.0:
        return (vmax + v) / (vmax - K * v)
    N = p[_N]
    return N + (N - 1.0) * (vmax - v) / (-7.56 * K * v - vmax)


@njit(cache=True, nogil=True)
def muscle_force(fl_code, fv_code, a, y, v, p):
    """Muscle force [N] for activation a, mass height y [m] (L = min(y, L0)) and rate v [m/s]."""
    L = y if y < p[_L0] else p[_L0]
    return a * fl_value(fl_code, L, p) * fv_value(fv_code, v, p) * p[_FMAX]


@njit(cache=True, nogil=True)
def ground_force(F, p):
    """What the ground transmits of a muscle force F: the leg cannot pull (if clamping is on)."""
    if p[_CLAMP] != 0.0 and F < 0.0:
        return 0.0
    return F


class MuscleLaw:
    """One model M[fl, fv] with its parameters: the object the actuator node and users hold."""

    def __init__(self, fl: str, fv: str, params: Params | None = None) -> None:
        self.fl, self.fv = fl, fv
        self.fl_code, self.fv_code = model_codes(fl, fv)
        self.params = params or Params()
        self._p = self.params.as_array()

    @property
    def name(self) -> str:
        return f'M[{self.fl},{self.fv}]'

    def force(self, activation: float, y: float, v: float) -> float:
        """Muscle force [N] (may be negative: see :meth:`ground_force`)."""
        return muscle_force(self.fl_code, self.fv_code, float(activation), float(y), float(v),
                            self._p)

    def ground_force(self, activation: float, y: float, v: float) -> float:
        """The force the leg applies to the ground (clamped at zero if the params say so)."""
        return ground_force(self.force(activation, y, v), self._p)

    def fl_factor(self, L):
        return np.vectorize(lambda x: fl_value(self.fl_code, x, self._p))(L)

    def fv_factor(self, v):
        return np.vectorize(lambda x: fv_value(self.fv_code, x, self._p))(v)
