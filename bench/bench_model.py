"""Benchmark of the model core: compiled batched cycles against solve_ivp, and the paper protocol.

Run: .venv/bin/python bench/bench_model.py [--quick]

1. Cycles per second of hop_ros.model.simulate_cycles against a plain per-cycle
   scipy.integrate.solve_ivp baseline (one call per stance, RK45 -- the paper's ODE45 --, rtol
   1e-10, atol 1e-12, take-off as a terminal event), on the same (pattern, release height) pairs,
   run side by side in this process; the baseline's y1 must agree to 1e-7 m.
   With NUMBA_DISABLE_JIT=1 (and --quick --pairs 50) the same kernel runs interpreted: what
   numba buys.
2. Wall time of the full paper protocol: 9 models x 3 GA repetitions (200 x 100), return maps,
   fixed points, convergence, and Table 3 with the mean pattern.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hop_ros.model.activation import load_pattern  # noqa: E402
from hop_ros.model.batch import simulate_cycles  # noqa: E402
from hop_ros.model.hopper import reference_cycle  # noqa: E402
from hop_ros.paths import pattern_path  # noqa: E402
from hop_ros.model.muscle import MODELS  # noqa: E402
from hop_ros.reproduce import reproduce  # noqa: E402


def workload(fl: str, fv: str, n: int, seed: int = 0):
    """What the GA evaluates once it has converged: the model's optimal pattern with one gene in
    five re-drawn (its mutation operator), released from 1.01 ... 1.20 m."""
    rng = np.random.default_rng(seed)
    levels = np.array([0, 0.25, 0.5, 0.75, 1.0])
    base = load_pattern(pattern_path(fl, fv)).genes
    genes = np.tile(base, (n, 1))
    hit = rng.random(genes.shape) < 0.2
    genes = np.where(hit, levels[rng.integers(0, 5, size=genes.shape)], genes)
    y0 = rng.uniform(1.01, 1.20, n)
    return genes, y0


def bench_cycles(n_fast: int, n_base: int) -> None:
    print(f'cycles: batch kernel ({n_fast} pairs per model) vs solve_ivp '
          f'({n_base} pairs per model), threads = {os.cpu_count()}')
    total_fast = total_base = 0.0
    count_fast = count_base = 0
    worst = 0.0
    for fl, fv in MODELS:
        genes, y0 = workload(fl, fv, n_fast)
        simulate_cycles(fl, fv, genes[:2], y0[:2])          # compile / load cache first
        t = time.perf_counter()
        res = simulate_cycles(fl, fv, genes, y0)
        total_fast += time.perf_counter() - t
        count_fast += n_fast
        t = time.perf_counter()
        base = [reference_cycle(fl, fv, genes[i], y0[i], method='RK45', max_step=np.inf,
                                split_at_grid=False) for i in range(n_base)]
        total_base += time.perf_counter() - t
        count_base += n_base
        for i, (status, y1, _T) in enumerate(base):
            assert status == res.status[i], (fl, fv, i, status, res.status[i])
            if status == 0:
                worst = max(worst, abs(y1 - res.y1[i]))
    fast = count_fast / total_fast
    slow = count_base / total_base
    kind = 'interpreted' if os.environ.get('NUMBA_DISABLE_JIT', '0') != '0' else 'compiled'
    print(f'  {kind}: {fast:12.0f} cycles/s')
    print(f'  solve_ivp: {slow:11.1f} cycles/s')
    print(f'  ratio:     {fast / slow:11.0f} x   (goal >= 1000 x)')
    print(f'  largest |y1 difference|: {worst:.2e} m (must be < 1e-7)')
    assert worst < 1e-7


def bench_protocol() -> None:
    t = time.perf_counter()
    rep = reproduce(optimize=True, seed=0, repetitions=3, progress=False)
    dt = time.perf_counter() - t
    n_stable = sum(1 for k, a in rep.table2.items() if a.stable)
    print(f'paper protocol (9 models x 3 GA runs of 200 x 100, return maps, Table 3): {dt:.1f} s '
          f'(goal <= 60 s); {n_stable} of 9 optimal patterns stable')


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--quick', action='store_true', help='fewer baseline cycles, no protocol')
    ap.add_argument('--pairs', type=int, default=4000,
                    help='compiled-path pairs per model (fewer for NUMBA_DISABLE_JIT=1 runs)')
    args = ap.parse_args()
    bench_cycles(n_fast=args.pairs, n_base=3 if args.quick else 10)
    if not args.quick:
        bench_protocol()


if __name__ == '__main__':
    main()
