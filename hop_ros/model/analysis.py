"""Stability and performance of a pattern: return map, fixed points, slope S, CEL, f, P.

Everything here is built on :func:`hop_ros.model.batch.simulate_cycles`, so the offline analysis,
the GA and the live nodes measure the same physics.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import brentq

from hop_ros.model.activation import GRID_STEP
from hop_ros.model.batch import simulate_cycles, trajectory
from hop_ros.model.params import Params

RETURN_MAP_RANGE = (1.01, 1.20)   # release heights the paper maps [m]
FIXED_POINT_RANGE = (1.0, 1.3)    # where fixed points are searched [m]
SLOPE_STEP = 1e-5                 # half-width of the central difference for S [m]


def time_weight(T):
    """w(T) of eq. (5): 1 up to 0.5 s, then 2 (1 - T)."""
    T = np.asarray(T, dtype=float)
    return np.where(T <= 0.5, 1.0, 2.0 * (1.0 - T))


def performance(y1, T, params: Params | None = None):
    """P = H * w(T); H = y1 ('apex', what the published tables use) or y1 - L0 ('hop')."""
    params = params or Params()
    y1 = np.asarray(y1, dtype=float)
    height = y1 if params.fitness_height == 'apex' else y1 - params.L0
    return height * time_weight(T)


@dataclass(frozen=True)
class ReturnMapEstimate:
    """A straight-line fit y_{n+1} = yfix + S (y_n - yfix) to observed apex pairs."""

    n: int
    S: float
    yfix: float
    S_stderr: float      # standard error of S (nan with fewer than 3 pairs)
    r2: float            # coefficient of determination of the fit
    spread: float        # standard deviation of the y_n used [m]: how perturbed the data are

    def to_dict(self) -> dict:
        return asdict(self)


def fit_return_map(y_n, y_next) -> ReturnMapEstimate:
    """Least-squares slope S and fixed point of apex pairs (y_n, y_{n+1}).

    S_stderr is the usual standard error of a regression slope; it is what the analysis node
    reports as its confidence. With no spread in y_n (all pairs at one height) S is undefined.
    """
    x = np.asarray(y_n, dtype=float)
    y = np.asarray(y_next, dtype=float)
    n = int(x.size)
    nan = math.nan
    if n < 2 or x.shape != y.shape:
        return ReturnMapEstimate(n, nan, nan, nan, nan, nan)
    xm, ym = x.mean(), y.mean()
    sxx = float(((x - xm) ** 2).sum())
    spread = math.sqrt(sxx / n)
    if sxx <= 1e-24:
        return ReturnMapEstimate(n, nan, nan, nan, nan, spread)
    S = float(((x - xm) * (y - ym)).sum() / sxx)
    intercept = ym - S * xm
    resid = y - (intercept + S * x)
    ss_res = float((resid ** 2).sum())
    ss_tot = float(((y - ym) ** 2).sum())
    r2 = 1.0 - ss_res / ss_tot if ss_tot > 0 else 1.0
    stderr = math.sqrt(ss_res / (n - 2) / sxx) if n > 2 else nan
    yfix = intercept / (1.0 - S) if S != 1.0 else nan
    return ReturnMapEstimate(n, S, float(yfix), stderr, r2, spread)
