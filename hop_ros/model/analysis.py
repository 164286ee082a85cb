"""Stability and performance of a pattern: return map, fixed points, slope S, CEL, f, P.

Everything here is built on :func:`hop_ros.model.batch.simulate_cycles`, so the offline analysis,
the GA and the live nodes measure the same physics.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import brentq

from hop_ros.model.activation import GRID_STEP
from hop_ros.model.batch import simulate_cycles, trajectory
from hop_ros.files import json_safe
from hop_ros.model.params import Params
from hop_ros.model.trigger import PatternTiming

RETURN_MAP_RANGE = (1.01, 1.20)   # release heights the paper maps [m]
FIXED_POINT_RANGE = (1.0, 1.3)    # where fixed points are searched [m]
SLOPE_STEP = 1e-5                 # half-width of the central difference for S [m]
# What analyze_pattern reports progress on, in order; a callback gets (stage, done, total).
ANALYSIS_STAGES = ('return map', 'fixed points', 'convergence', 'CEL, f, P')
Progress = Callable[[str, int, int], None]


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


# --- the offline analysis of a pattern -------------------------------------------------------

IDENTITY_TOL = 1e-9     # |y1 - y0| below this on the whole grid: the map is the identity


def return_map(fl: str, fv: str, genes, y0s, params: Params | None = None, *,
               grid_step: float = GRID_STEP, control_period: float | None = None,
               timing: PatternTiming | None = None):
    """y1 for each release height (nan where the cycle fails); ``timing``: the pattern's trigger
    (default the apex; for the clock, the map at phase 0)."""
    res = simulate_cycles(fl, fv, genes, np.asarray(y0s, dtype=float), params,
                          grid_step=grid_step, control_period=control_period, timing=timing)
    return np.where(res.ok, res.y1, np.nan)


@dataclass(frozen=True)
class FixedPoint:
    y: float
    S: float
    stable: bool

    def to_dict(self) -> dict:
        return {'y': self.y, 'S': self.S, 'stable': self.stable}


def slope(fl, fv, genes, y, params=None, *, grid_step=GRID_STEP, control_period=None,
          step=None, timing=None) -> float:
    """S = dy1/dy0 at y by central difference (step 1e-5 m, or 1e-3 m for the sampled map,
    which is only piecewise smooth)."""
    h = step if step is not None else (SLOPE_STEP if control_period is None else 1e-3)
    y1 = return_map(fl, fv, genes, [y - h, y + h], params, grid_step=grid_step,
                    control_period=control_period, timing=timing)
    return float((y1[1] - y1[0]) / (2 * h))


def fixed_points(fl: str, fv: str, genes, params: Params | None = None, *,
                 grid_step: float = GRID_STEP, control_period: float | None = None,
                 lo: float = FIXED_POINT_RANGE[0], hi: float = FIXED_POINT_RANGE[1],
                 resolution: float = 1e-3, release_height: float | None = None,
                 timing: PatternTiming | None = None,
                 progress: Progress | None = None) -> tuple[list[FixedPoint], bool]:
    """All fixed points y1(y) = y in [lo, hi], with S at each, and whether the map is the identity.

    Sign changes of y1(y) - y on a grid of ``resolution`` are refined with brentq. A map that is
    the identity (the conservative Fv-constant models under constant activation) has every height
    as a fixed point; it is reported as identity=True with the single point ``release_height``
    (the height the pattern was optimised for) and S = 1. ``progress('fixed points', i, n)``
    is called as the n - 1 grid intervals are refined.
    """
    ys = np.arange(lo + resolution / 2, hi, resolution)
    g = return_map(fl, fv, genes, ys, params, grid_step=grid_step,
                   control_period=control_period, timing=timing) - ys
    if np.all(np.isfinite(g)) and np.max(np.abs(g)) < IDENTITY_TOL:
        y = float(release_height if release_height is not None else ys[len(ys) // 2])
        return [FixedPoint(y, 1.0, False)], True

    def gap(y: float) -> float:
        return float(return_map(fl, fv, genes, [y], params, grid_step=grid_step,
                                control_period=control_period, timing=timing)[0] - y)

    points = []
    for i in range(len(ys) - 1):
        if progress is not None:
            progress('fixed points', i, len(ys) - 1)
        a, b = g[i], g[i + 1]
        if not (np.isfinite(a) and np.isfinite(b)):
            continue
        # Where the map is locally the identity (|y1 - y0| at rounding level) sign changes are
        # noise, not fixed points.
        if max(abs(a), abs(b)) < IDENTITY_TOL:
            continue
        if a * b >= 0.0:
            continue
        y = float(brentq(gap, ys[i], ys[i + 1], xtol=1e-13, rtol=1e-14))
        S = slope(fl, fv, genes, y, params, grid_step=grid_step, control_period=control_period,
                  timing=timing)
        points.append(FixedPoint(y, S, bool(abs(S) < 1.0)))
    return points, False


def nearest_fixed_point(fl: str, fv: str, genes, release_height: float,
                        params: Params | None = None, *, grid_step: float = GRID_STEP,
                        control_period: float | None = None,
                        timing: PatternTiming | None = None) -> FixedPoint | None:
    """The fixed point nearest ``release_height`` (what a run from there hops around), or None."""
    points, _ = fixed_points(fl, fv, genes, params, grid_step=grid_step,
                             control_period=control_period, release_height=release_height,
                             timing=timing)
    return min(points, key=lambda p: abs(p.y - release_height)) if points else None


def choose_primary(points: list[FixedPoint], identity: bool, release_height: float,
                   y_start: float, ok_start: bool) -> FixedPoint | None:
    """The primary fixed point: the one the iterated map reaches from the release height (it
    ended at ``y_start``, converged if ``ok_start``), else the one nearest the release height."""
    if identity:
        return points[0]
    hits = [p for p in points if ok_start and abs(p.y - y_start) < 1e-6]
    if hits:
        return hits[0]
    if points:
        return min(points, key=lambda p: abs(p.y - release_height))
    return None


def primary_fixed_point(fl: str, fv: str, genes, release_height: float,
                        params: Params | None = None, *, grid_step: float = GRID_STEP,
                        control_period: float | None = None,
                        timing: PatternTiming | None = None
                        ) -> tuple[FixedPoint | None, bool]:
    """(primary fixed point or None, whether the map is the identity), as analyze_pattern picks
    it (:func:`choose_primary`)."""
    kw = dict(grid_step=grid_step, control_period=control_period, timing=timing)
    points, identity = fixed_points(fl, fv, genes, params, release_height=release_height, **kw)
    finals, conv = iterate_map(fl, fv, genes, [release_height], params, **kw)
    return choose_primary(points, identity, release_height, finals[0], conv[0]), identity


def iterate_map(fl: str, fv: str, genes, y0s, params: Params | None = None, *,
                grid_step: float = GRID_STEP, control_period: float | None = None,
                iterations: int = 400, tol: float = 1e-9, timing: PatternTiming | None = None,
                progress: Progress | None = None):
    """Iterate the apex map from each release height; returns (final heights, converged mask).

    Converged: the last step moved less than ``tol`` (a fixed point reached) and no cycle failed.
    ``progress('convergence', k, iterations)`` is called before iteration k.
    """
    y = np.asarray(y0s, dtype=float).copy()
    alive = np.ones(y.shape, dtype=bool)
    moved = np.full(y.shape, np.inf)
    for k in range(iterations):
        if progress is not None:
            progress('convergence', k, iterations)
        idx = np.flatnonzero(alive & (moved >= tol))
        if idx.size == 0:
            break
        y1 = return_map(fl, fv, genes, y[idx], params, grid_step=grid_step,
                        control_period=control_period, timing=timing)
        bad = ~np.isfinite(y1)
        alive[idx[bad]] = False
        good = idx[~bad]
        moved[good] = np.abs(y1[~bad] - y[good])
        y[good] = y1[~bad]
    converged = alive & (moved < tol)
    return y, converged


CEL_READINGS = ('half', 'full')


def cel(fl: str, fv: str, genes, y0: float, params: Params | None = None, *,
        grid_step: float = GRID_STEP, substeps: int = 200, reading: str = 'half',
        timing: PatternTiming | None = None) -> float:
    """Elasticity coefficient of the stance from y0 (docs/model.md, eq. 6).

    reading 'half' (default, lands near the published values): CEL = 1 - D / (Dmax / 2);
    'full': CEL = 1 - D / Dmax. D is the sum of the absolute lobe areas of the force-compression
    loop: the integral over compression x of |F_compression(x) - F_extension(x)|;
    Dmax = max F * max x.
    """
    if reading not in CEL_READINGS:
        from hop_ros.model.errors import ModelInputError
        raise ModelInputError(f'reading={reading!r}: expected one of {", ".join(CEL_READINGS)}')
    params = params or Params()
    status, tr = trajectory(fl, fv, genes, y0, params, grid_step=grid_step, substeps=substeps,
                            timing=timing)
    if status != 0 or tr['y'].size < 4:
        return math.nan
    x = params.L0 - tr['y']
    F = tr['F']
    bottom = int(np.argmax(x))
    xmax = float(x[bottom])
    if xmax <= 0:
        return math.nan
    xc, Fc = x[:bottom + 1], F[:bottom + 1]
    xe, Fe = x[bottom:][::-1], F[bottom:][::-1]
    grid = np.linspace(0.0, xmax, 4001)
    # np.interp needs increasing abscissae; a branch is monotone except for rounding near ends.
    fc = np.interp(grid, np.maximum.accumulate(xc), Fc)
    fe = np.interp(grid, np.maximum.accumulate(xe), Fe)
    D = float(np.trapezoid(np.abs(fc - fe), grid))
    Dmax = float(F.max()) * xmax
    return 1.0 - D / (Dmax / 2.0 if reading == 'half' else Dmax)


@dataclass
class PatternAnalysis:
    """What `hop-ros analyze` reports for one pattern on one model."""

    fl: str
    fv: str
    yfix: float
    S: float
    CEL: float
    f: float
    P: float
    stable: bool
    identity: bool
    fixed_points: list[FixedPoint]
    converges_from: dict
    return_map: dict

    def to_dict(self) -> dict:
        d = {k: getattr(self, k) for k in ('fl', 'fv', 'yfix', 'S', 'CEL', 'f', 'P', 'stable',
                                           'identity')}
        d['fixed_points'] = [p.to_dict() for p in self.fixed_points]
        d['converges_from'] = self.converges_from
        d['return_map'] = self.return_map
        return json_safe(d)


def analyze_pattern(fl: str, fv: str, genes, release_height: float,
                    params: Params | None = None, *, grid_step: float = GRID_STEP,
                    control_period: float | None = None, map_points: int = 20,
                    timing: PatternTiming | None = None,
                    progress: Progress | None = None) -> PatternAnalysis:
    """Return map over 1.01 ... 1.20 m, all fixed points in 1.0 ... 1.3 m with S, and CEL, f, P
    and convergence at the primary fixed point.

    The primary fixed point is the one the iterated map reaches from the pattern's release height
    (the periodic hop the pattern was optimised for); if it reaches none, the fixed point nearest
    the release height. Convergence is checked from every release height of the return map.
    With ``control_period`` everything but CEL is of the sampled-control model; ``timing`` is the
    pattern's trigger (default the apex, as in the paper). ``progress(stage, done, total)`` is
    told where the work is (stages: ANALYSIS_STAGES); the cost grows at least as 1 / grid_step
    (RK4 steps on the grid): seconds on the finest grid a pattern may have.
    """
    report = progress or (lambda stage, done, total: None)
    params = params or Params()
    genes = np.asarray(genes, dtype=float)
    kw = dict(grid_step=grid_step, control_period=control_period, timing=timing)
    y0s = np.round(np.linspace(*RETURN_MAP_RANGE, map_points), 6)
    report('return map', 0, 1)
    y1s = return_map(fl, fv, genes, y0s, params, **kw)
    report('fixed points', 0, 1)
    points, identity = fixed_points(fl, fv, genes, params, release_height=release_height,
                                    progress=report, **kw)
    # The release heights of the map and the pattern's own release height, iterated together.
    finals, conv = iterate_map(fl, fv, genes, np.append(y0s, release_height), params,
                               progress=report, **kw)
    (y_start, finals), (ok_start, conv) = (finals[-1], finals[:-1]), (conv[-1], conv[:-1])
    stable_pts = [p for p in points if p.stable]

    def reaches_stable(y_final: float, ok: bool) -> bool:
        return ok and any(abs(y_final - p.y) < 1e-6 for p in stable_pts)

    to_stable = [reaches_stable(y, ok) for y, ok in zip(finals, conv)]
    primary = choose_primary(points, identity, release_height, y_start, ok_start)
    if primary is None:
        yfix = S = CEL = f = P = math.nan
        stable = False
    else:
        report('CEL, f, P', 0, 1)
        yfix, S, stable = primary.y, primary.S, primary.stable
        # f and P of the model analysed (sampled or continuous); CEL from the continuous stance,
        # the only one with a force-length trace.
        res = simulate_cycles(fl, fv, genes, yfix, params, **kw)
        T = float(res.T[0])
        f = 1.0 / T
        P = float(performance(res.y1[0], T, params))
        CEL = cel(fl, fv, genes, yfix, params, grid_step=grid_step, timing=timing)
    return PatternAnalysis(
        fl=fl, fv=fv, yfix=yfix, S=S, CEL=CEL, f=f, P=P, stable=stable, identity=identity,
        fixed_points=points,
        converges_from={'heights': [float(y) for y in y0s],
                        'converged': [bool(c) for c in to_stable],
                        'all': bool(all(to_stable)),
                        'limits': json_safe([float(y) for y in finals])},
        return_map={'y0': [float(y) for y in y0s], 'y1': json_safe([float(y) for y in y1s])})
