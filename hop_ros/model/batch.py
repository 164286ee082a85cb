"""The fast path: many (pattern, release height) cycles at once, compiled and run in parallel.

``simulate_cycles`` is what the GA, the return maps and the benchmarks call. It runs the same
kernels as a single cycle (hopper.cycle_kernel / hopper.sampled_hops_kernel), one per pair,
spread over the machine's cores with numba's prange.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from hop_ros.model.activation import GRID_STEP
from hop_ros.model.errors import ModelInputError
from hop_ros.model.hopper import (NO_APEX, OK, OUT_FIELDS, STATUS_NAMES, cycle_kernel,
                                  sampled_hops_kernel)
from hop_ros.model.muscle import model_codes
from hop_ros.model.params import Params
from hop_ros.model.trigger import APEX_TIMING, PatternTiming

SUBSTEPS = 20            # RK4 steps per activation grid interval (1.25 ms at 25 ms)
MAX_STANCE = 1.0         # [s] no take-off by then is "no take-off" (T > 1 s has P <= 0)
COLLAPSE_HEIGHT = 0.5    # [m] a leg shorter than this is "collapse"
SERIAL_BELOW = 32        # batches of at most this many cycles run on one thread


@dataclass(frozen=True)
class CycleResult:
    """Per-pair outcome of one apex-to-apex cycle; arrays of shape (n,)."""

    y1: np.ndarray       # next apex height [m] (nan where not ok)
    T: np.ndarray        # cycle duration [s]
    status: np.ndarray   # hopper.OK, NO_TAKEOFF, COLLAPSE, BAD_INPUT, NO_APEX
    t_td: np.ndarray     # touch-down time [s] (continuous mode)
    t_to: np.ndarray     # take-off time [s] (continuous mode)
    v_td: np.ndarray
    v_to: np.ndarray
    F_peak: np.ndarray   # peak ground force [N] (continuous mode)
    x_max: np.ndarray    # maximum leg compression [m] (continuous mode)

    @property
    def ok(self) -> np.ndarray:
        return self.status == OK

    def status_names(self) -> list[str]:
        return [STATUS_NAMES[int(s)] for s in self.status]


@njit(cache=True, parallel=True, nogil=True)
def _continuous_batch(fl, fv, genes, grid, y0, p, substeps, max_stance, collapse, out, status,
                      trigger, s_apex, touchdown_time, period):
    n = y0.shape[0]
    no_rec = np.empty((0, 4))
    for i in prange(n):
        row = np.empty(out.shape[1])
        s, _ = cycle_kernel(fl, fv, genes[i], grid, y0[i], p, substeps, max_stance, collapse,
                            row, no_rec, trigger, s_apex[i], touchdown_time, period)
        status[i] = s
        for j in range(out.shape[1]):
            out[i, j] = row[j]


@njit(cache=True, nogil=True)
def _continuous_serial(fl, fv, genes, grid, y0, p, substeps, max_stance, collapse, out, status,
                       trigger, s_apex, touchdown_time, period):
    """_continuous_batch on one thread: for the few cycles of a root search or a map iteration,
    where waking the thread pool costs more than the cycles (the same kernel, the same numbers)."""
    n = y0.shape[0]
    no_rec = np.empty((0, 4))
    row = np.empty(out.shape[1])
    for i in range(n):
        s, _ = cycle_kernel(fl, fv, genes[i], grid, y0[i], p, substeps, max_stance, collapse,
                            row, no_rec, trigger, s_apex[i], touchdown_time, period)
        status[i] = s
        for j in range(out.shape[1]):
            out[i, j] = row[j]


@njit(cache=True, parallel=True, nogil=True)
def _sampled_batch(fl, fv, genes, grid, y0, p, Ts, max_steps, out, status, trigger, s_apex,
                   touchdown_time, period):
    n = y0.shape[0]
    for i in prange(n):
        apex = np.empty(1)
        times = np.empty(1)
        if not (y0[i] >= p[0]) or not math.isfinite(y0[i]):
            status[i] = 3
            continue
        got = sampled_hops_kernel(fl, fv, genes[i], grid, y0[i], Ts, max_steps, p, apex, times,
                                  trigger, s_apex[i], touchdown_time, period)
        if got == 1:
            out[i, 0] = apex[0]
            out[i, 1] = times[0]
            status[i] = 0
        else:
            status[i] = NO_APEX


def _as_batch(activation, y0) -> tuple[np.ndarray, np.ndarray]:
    genes = np.asarray(activation, dtype=np.float64)
    if genes.ndim == 1:
        genes = genes[None, :]
    if genes.ndim != 2 or genes.shape[1] < 2:
        raise ModelInputError(f'activation of shape {np.shape(activation)}: expected (genes,) '
                              f'or (n, genes) with at least 2 genes')
    if not np.all(np.isfinite(genes)) or genes.min() < 0.0 or genes.max() > 1.0:
        raise ModelInputError('activation: expected finite values in [0, 1]')
    y0 = np.atleast_1d(np.asarray(y0, dtype=np.float64))
    if y0.ndim != 1:
        raise ModelInputError(f'y0 of shape {y0.shape}: expected a scalar or shape (n,)')
    n = max(genes.shape[0], y0.shape[0])
    if genes.shape[0] not in (1, n) or y0.shape[0] not in (1, n):
        raise ModelInputError(f'activation has {genes.shape[0]} rows and y0 {y0.shape[0]} '
                              f'values: expected equal counts, or one of them 1')
    genes = np.ascontiguousarray(np.broadcast_to(genes, (n, genes.shape[1])))
    y0 = np.ascontiguousarray(np.broadcast_to(y0, (n,)))
    return genes, y0


def _phases(phase, n: int) -> np.ndarray:
    if phase is None:
        return np.zeros(n)
    s = np.atleast_1d(np.asarray(phase, dtype=np.float64))
    if s.ndim != 1 or s.shape[0] not in (1, n) or not np.all(np.isfinite(s)):
        raise ModelInputError(f'phase of shape {s.shape}: expected finite values, a scalar or '
                              f'one per cycle ({n})')
    return np.ascontiguousarray(np.broadcast_to(s, (n,)))


def simulate_cycles(fl: str, fv: str, activation, y0, params: Params | None = None, *,
                    grid_step: float = GRID_STEP, substeps: int = SUBSTEPS,
                    control_period: float | None = None, max_stance: float = MAX_STANCE,
                    collapse_height: float = COLLAPSE_HEIGHT,
                    timing: PatternTiming | None = None, phase=None) -> CycleResult:
    """Simulate one apex-to-apex cycle for each (pattern, release height) pair.

    activation: shape (genes,) or (n, genes); y0: scalar or shape (n,) (either broadcasts).
    control_period: None for the continuous model; a period Ts [s] for the sampled-control mode
    (muscle force held over each period, as a simulator fed by an actuator node over ROS applies
    it; only y1, T and status are filled then). timing: what starts the pattern (trigger.py;
    default the apex, as in the paper); phase: the pattern time at the starting apex, scalar or
    (n,) (default 0; the clock trigger's phase). Failed cycles are reported in ``status`` with y1 =
    nan, never raised.
    """
    fl_code, fv_code = model_codes(fl, fv)
    params = params or Params()
    genes, y0 = _as_batch(activation, y0)
    n = y0.shape[0]
    trigger, td_time, period = (timing or APEX_TIMING).kernel_args()
    s_apex = _phases(phase, n)
    out = np.full((n, len(OUT_FIELDS)), np.nan)
    status = np.zeros(n, dtype=np.int64)
    p = params.as_array()
    if control_period is None:
        if int(substeps) < 1:
            raise ModelInputError(f'substeps={substeps!r}: expected an integer >= 1')
        batch = _continuous_batch if n > SERIAL_BELOW else _continuous_serial
        batch(fl_code, fv_code, genes, float(grid_step), y0, p, int(substeps),
              float(max_stance), float(collapse_height), out, status, trigger, s_apex, td_time,
              period)
    else:
        Ts = float(control_period)
        if not (math.isfinite(Ts) and 0.0 < Ts <= 0.1):
            raise ModelInputError(f'control_period={control_period!r}: expected a number in '
                                  f'(0, 0.1] s')
        max_steps = int(math.ceil(4.0 / Ts))
        _sampled_batch(fl_code, fv_code, genes, float(grid_step), y0, p, Ts, max_steps, out,
                       status, trigger, s_apex, td_time, period)
    return CycleResult(y1=out[:, 0], T=out[:, 1], status=status, t_td=out[:, 2],
                       t_to=out[:, 3], v_td=out[:, 4], v_to=out[:, 5], F_peak=out[:, 6],
                       x_max=out[:, 7])


def trajectory(fl: str, fv: str, activation, y0: float, params: Params | None = None, *,
               grid_step: float = GRID_STEP, substeps: int = SUBSTEPS,
               max_rows: int = 100_000, timing: PatternTiming | None = None,
               phase: float = 0.0) -> tuple[int, dict[str, np.ndarray]]:
    """The stance trajectory of one continuous cycle: (status, dict of t, y, v, F and outputs).

    t is the time since the apex (for every trigger)."""
    trigger, td_time, period = (timing or APEX_TIMING).kernel_args()
    fl_code, fv_code = model_codes(fl, fv)
    params = params or Params()
    genes = np.ascontiguousarray(np.asarray(activation, dtype=np.float64))
    rec = np.empty((max_rows, 4))
    out = np.empty(len(OUT_FIELDS))
    status, rows = cycle_kernel(fl_code, fv_code, genes, float(grid_step), float(y0),
                                params.as_array(), int(substeps), MAX_STANCE, COLLAPSE_HEIGHT,
                                out, rec, trigger, float(phase), td_time, period)
    result = {name: rec[:rows, j] for j, name in enumerate(('t', 'y', 'v', 'F'))}
    result.update({name: float(out[j]) for j, name in enumerate(OUT_FIELDS)})
    return int(status), result


def sampled_hops(fl: str, fv: str, activation, y0: float, n_hops: int, control_period: float,
                 params: Params | None = None, *, grid_step: float = GRID_STEP,
                 max_steps: int | None = None,
                 timing: PatternTiming | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Apex heights and times of ``n_hops`` consecutive sampled-control hops from release at y0.

    The sample grid runs on from one hop to the next (it is not re-aligned at the apex), exactly
    as the live lockstep loop steps; ``timing`` is the pattern's trigger (default the apex), fed
    with the same events a live :class:`hop_ros.model.trigger.PatternClock` sees. Fewer apexes
    are returned if the hopper fails.
    """
    trigger, td_time, period = (timing or APEX_TIMING).kernel_args()
    fl_code, fv_code = model_codes(fl, fv)
    params = params or Params()
    genes = np.ascontiguousarray(np.asarray(activation, dtype=np.float64))
    Ts = float(control_period)
    if max_steps is None:
        max_steps = int(math.ceil((n_hops + 1) * 2.0 / Ts))
    apex = np.empty(int(n_hops))
    times = np.empty(int(n_hops))
    got = sampled_hops_kernel(fl_code, fv_code, genes, float(grid_step), float(y0), Ts,
                              int(max_steps), params.as_array(), apex, times, trigger, 0.0,
                              td_time, period)
    return apex[:got].copy(), times[:got].copy()
