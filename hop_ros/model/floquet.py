"""Multipliers of the apex maps: finite-difference Jacobians with a step study, and the 2-D map of
a pattern on a free clock.

Under the apex or the touch-down trigger the state at an apex is its height alone: the map
y1(y0) has one multiplier, its slope S. Under the clock trigger the pattern does not restart at
the apex, so the state is (apex height y, phase phi), phi being the clock's pattern time at the
apex, wrapped into [-P/2, P/2): the map (y, phi) -> (y1, phi1) with phi1 = phi + T - P (wrapped)
has two multipliers, the eigenvalues of its Jacobian at the fixed point. Both kinds are computed
by the same central differences (:func:`jacobian_study`), at several steps so that the
truncation and rounding error can be seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from hop_ros.files import json_safe
from hop_ros.model.activation import GRID_STEP
from hop_ros.model.analysis import RETURN_MAP_RANGE, SLOPE_STEP, return_map
from hop_ros.model.batch import simulate_cycles
from hop_ros.model.errors import ModelInputError
from hop_ros.model.params import Params
from hop_ros.model.trigger import PatternTiming

STEPS = (1e-3, 1e-4, 1e-5, 1e-6)   # finite-difference steps of the study [m] and [s]
REPORTED_STEP = SLOPE_STEP          # the step whose multipliers are reported (S uses it too)
# A multiplier this close to the unit circle is neutral (the paper's "indifferent"), not stable:
# a conservative stance on the clock has multipliers exactly on it, which the differences put
# within ~1e-5 of it on either side.
NEUTRAL_TOL = 1e-3


def wrap_phase(phi, period: float):
    """phi wrapped into [-period/2, period/2)."""
    return phi - period * np.floor(np.asarray(phi, dtype=float) / period + 0.5)


def jacobian(f: Callable[[np.ndarray], np.ndarray], x, step: float) -> np.ndarray:
    """Central-difference Jacobian of f at x; f takes and returns (n, d) batches of points."""
    x = np.asarray(x, dtype=float)
    d = x.size
    points = np.repeat(x[None, :], 2 * d, axis=0)
    for j in range(d):
        points[2 * j, j] += step
        points[2 * j + 1, j] -= step
    values = np.asarray(f(points), dtype=float).reshape(2 * d, -1)
    return np.stack([(values[2 * j] - values[2 * j + 1]) / (2 * step) for j in range(d)], axis=1)


@dataclass
class Multipliers:
    """Eigenvalues of a map's Jacobian at a fixed point, with the step study behind them."""

    point: list[float]
    jacobian: list[list[float]]          # at REPORTED_STEP
    values: list[complex]                # eigenvalues at REPORTED_STEP, largest modulus first
    step_study: list[dict] = field(default_factory=list)

    @property
    def moduli(self) -> list[float]:
        return [abs(v) for v in self.values]

    @property
    def stable(self) -> bool:
        """Every multiplier inside the unit circle, by more than NEUTRAL_TOL."""
        return bool(self.values) and max(self.moduli) < 1.0 - NEUTRAL_TOL

    @property
    def verdict(self) -> str:
        """'stable', 'neutral' (largest |multiplier| within NEUTRAL_TOL of 1) or 'unstable'."""
        if not self.values:
            return 'unknown'
        top = max(self.moduli)
        if abs(top - 1.0) <= NEUTRAL_TOL:
            return 'neutral'
        return 'stable' if top < 1.0 else 'unstable'

    @property
    def spread(self) -> float:
        """Largest change of a multiplier between the reported step and 10x either side."""
        ref = np.array(self.values)
        worst = 0.0
        for row in self.step_study:
            if row['step'] in (REPORTED_STEP * 10, REPORTED_STEP / 10):
                vals = np.array([complex(v['re'], v['im']) for v in row['multipliers']])
                if vals.size == ref.size:
                    worst = max(worst, float(np.max(np.abs(vals - ref))))
        return worst

    def to_dict(self) -> dict:
        return json_safe({'point': self.point, 'jacobian': self.jacobian,
                          'multipliers': [_cplx(v) for v in self.values],
                          'moduli': self.moduli, 'stable': self.stable,
                          'verdict': self.verdict,
                          'step_spread': self.spread, 'step_study': self.step_study})


def _cplx(v) -> dict:
    v = complex(v)
    return {'re': v.real, 'im': v.imag}


def _eig(J: np.ndarray) -> list[complex]:
    if not np.all(np.isfinite(J)):
        return []
    vals = np.linalg.eigvals(J)
    return sorted((complex(v) for v in vals), key=lambda v: -abs(v))


def jacobian_study(f, x, steps=STEPS) -> Multipliers:
    """Jacobian and eigenvalues of f at x for each step; the reported ones at REPORTED_STEP."""
    study = []
    reported = None
    for h in steps:
        J = jacobian(f, x, h)
        vals = _eig(J)
        study.append({'step': h, 'jacobian': J.tolist(), 'multipliers': [_cplx(v) for v in vals]})
        if h == REPORTED_STEP:
            reported = (J, vals)
    if reported is None:
        J = jacobian(f, x, REPORTED_STEP)
        reported = (J, _eig(J))
    return Multipliers(point=[float(v) for v in np.atleast_1d(x)], jacobian=reported[0].tolist(),
                       values=reported[1], step_study=study)


# --- the 1-D maps (apex, touch-down) ---------------------------------------------------------

def height_map_multiplier(fl: str, fv: str, genes, y_fix: float, params: Params | None = None, *,
                          grid_step: float = GRID_STEP, control_period: float | None = None,
                          timing: PatternTiming | None = None, steps=STEPS) -> Multipliers:
    """The single multiplier of y1(y0) at y_fix (= its slope S) with the step study."""
    def f(points):
        return return_map(fl, fv, genes, points[:, 0], params, grid_step=grid_step,
                          control_period=control_period, timing=timing)[:, None]
    return jacobian_study(f, [y_fix], steps)


# --- the 2-D map of the clock ----------------------------------------------------------------

def clock_map(fl: str, fv: str, genes, timing: PatternTiming, y0, phase0,
              params: Params | None = None, *, grid_step: float = GRID_STEP,
              control_period: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(y1, phi1) from apexes (y0, phi0) with the pattern on the clock; nan where a cycle fails."""
    if timing.trigger != 'clock':
        raise ModelInputError(f'clock_map needs the clock trigger, not {timing.trigger!r}')
    y0 = np.atleast_1d(np.asarray(y0, dtype=float))
    phase0 = np.broadcast_to(np.atleast_1d(np.asarray(phase0, dtype=float)), y0.shape)
    res = simulate_cycles(fl, fv, genes, y0, params, grid_step=grid_step,
                          control_period=control_period, timing=timing, phase=phase0)
    y1 = np.where(res.ok, res.y1, np.nan)
    phase1 = np.where(res.ok, wrap_phase(phase0 + res.T, timing.period), np.nan)
    return y1, phase1


@dataclass
class ClockAnalysis:
    """The clock trigger's 2-D apex map at its fixed point."""

    fl: str
    fv: str
    timing: PatternTiming
    fixed_point: tuple[float, float] | None      # (y [m], phi [s])
    multipliers: Multipliers | None
    converges_from: dict
    grid: dict
    checks: dict

    @property
    def stable(self) -> bool:
        return self.multipliers is not None and self.multipliers.stable and \
            bool(self.converges_from.get('any'))

    def to_dict(self) -> dict:
        fp = None if self.fixed_point is None else \
            {'y': self.fixed_point[0], 'phase': self.fixed_point[1]}
        return json_safe({
            'fl': self.fl, 'fv': self.fv, 'trigger': 'clock', 'timing': self.timing.to_dict(),
            'fixed_point': fp, 'stable': self.stable,
            'floquet': None if self.multipliers is None else self.multipliers.to_dict(),
            'converges_from': self.converges_from, 'checks': self.checks, 'map': self.grid})


def clock_fixed_point(fl: str, fv: str, genes, timing: PatternTiming,
                      params: Params | None = None, *, start: tuple[float, float] | None = None,
                      grid_step: float = GRID_STEP, control_period: float | None = None,
                      tol: float = 1e-12, iterations: int = 30) -> tuple[float, float] | None:
    """Newton on (y1, phi1) = (y, phi) from ``start`` (default: the reference cycle, phase 0).

    The reference cycle of :func:`hop_ros.model.trigger.nominal_timing` is a fixed point by
    construction (period = its duration); Newton then only confirms it. None if Newton fails.
    """
    x = np.array(start if start is not None else (timing.reference_height, 0.0), dtype=float)
    kw = dict(grid_step=grid_step, control_period=control_period)

    def F(points):
        y1, p1 = clock_map(fl, fv, genes, timing, points[:, 0], points[:, 1], params, **kw)
        return np.stack([y1, p1], axis=1)

    for _ in range(iterations):
        gx = F(x[None, :])[0] - x
        if not np.all(np.isfinite(gx)):
            return None
        if np.max(np.abs(gx)) < tol:
            return float(x[0]), float(x[1])
        J = jacobian(F, x, REPORTED_STEP) - np.eye(2)
        try:
            dx = np.linalg.solve(J, -gx)
        except np.linalg.LinAlgError:
            dx = np.linalg.lstsq(J, -gx, rcond=None)[0]
        x = x + dx
    gx = F(x[None, :])[0] - x
    return (float(x[0]), float(x[1])) if np.all(np.isfinite(gx)) and \
        np.max(np.abs(gx)) < 1e-9 else None


def iterate_clock_map(fl, fv, genes, timing, y0s, phase0s, params=None, *, grid_step=GRID_STEP,
                      control_period=None, iterations: int = 400, tol: float = 1e-9):
    """Iterate the clock map from each (y0, phi0); returns (final y, final phi, converged)."""
    y = np.array(y0s, dtype=float)
    ph = np.broadcast_to(np.asarray(phase0s, dtype=float), y.shape).copy()
    alive = np.ones(y.shape, dtype=bool)
    moved = np.full(y.shape, np.inf)
    for _ in range(iterations):
        idx = np.flatnonzero(alive & (moved >= tol))
        if idx.size == 0:
            break
        y1, p1 = clock_map(fl, fv, genes, timing, y[idx], ph[idx], params, grid_step=grid_step,
                           control_period=control_period)
        bad = ~(np.isfinite(y1) & np.isfinite(p1))
        alive[idx[bad]] = False
        good = idx[~bad]
        moved[good] = np.maximum(np.abs(y1[~bad] - y[good]),
                                 np.abs(wrap_phase(p1[~bad] - ph[good], timing.period)))
        y[good], ph[good] = y1[~bad], p1[~bad]
    return y, ph, alive & (moved < tol)


def analyze_clock(fl: str, fv: str, genes, timing: PatternTiming, params: Params | None = None,
                  *, grid_step: float = GRID_STEP, control_period: float | None = None,
                  map_points: int = 20, phase_points: int = 9, steps=STEPS) -> ClockAnalysis:
    """Fixed point, Floquet multipliers (with the step study), convergence from every release
    height of the return map at phase 0, and the map on a (y0, phi0) grid.

    ``checks`` holds what the Jacobian J must give for the other triggers at the same orbit:
    J[0][0] is the apex trigger's S (at phase 0 the clock's cycle is the apex-triggered one), and
    J[0][0] - J[0][1] / (g t_td) is the touch-down trigger's S (holding the pattern time at
    touch-down fixed moves the phase by -dt_td/dy0 = -1 / (g t_td)).
    """
    params = params or Params()
    kw = dict(grid_step=grid_step, control_period=control_period)
    fp = clock_fixed_point(fl, fv, genes, timing, params, **kw)
    mult = None
    checks: dict = {}
    if fp is not None:
        def F(points):
            y1, p1 = clock_map(fl, fv, genes, timing, points[:, 0], points[:, 1], params, **kw)
            return np.stack([y1, p1], axis=1)
        mult = jacobian_study(F, list(fp), steps)
        J = np.array(mult.jacobian)
        t_td = math.sqrt(2.0 * (fp[0] - params.L0) / params.g)
        checks = {'S_apex_from_J': float(J[0, 0]),
                  'S_touchdown_from_J': float(J[0, 0] - J[0, 1] / (params.g * t_td)),
                  'apex_phase_is_zero': abs(fp[1]) < 1e-9}
    y0s = np.round(np.linspace(*RETURN_MAP_RANGE, map_points), 6)
    fy, fph, conv = iterate_clock_map(fl, fv, genes, timing, y0s, 0.0, params, **kw)
    reached = [bool(c and fp is not None and abs(a - fp[0]) < 1e-6 and
                    abs(wrap_phase(b - fp[1], timing.period)) < 1e-6)
               for a, b, c in zip(fy, fph, conv)]
    converges = {'heights': [float(y) for y in y0s], 'phase': 0.0, 'converged': reached,
                 'all': all(reached), 'any': any(reached),
                 'limits': json_safe([[float(a), float(b)] for a, b in zip(fy, fph)])}
    phases = np.linspace(-0.1, 0.1, phase_points) if phase_points > 1 else np.zeros(1)
    Y, PH = np.meshgrid(y0s, phases, indexing='ij')
    y1, p1 = clock_map(fl, fv, genes, timing, Y.ravel(), PH.ravel(), params, **kw)
    grid = {'y0': [float(y) for y in y0s], 'phase0': [float(p) for p in phases],
            'y1': json_safe(y1.reshape(Y.shape).tolist()),
            'phase1': json_safe(p1.reshape(Y.shape).tolist())}
    return ClockAnalysis(fl, fv, timing, fp, mult, converges, grid, checks)
