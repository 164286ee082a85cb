"""Helpers for the analysis/suite/packaging tests: bounded waits on real rclpy executors."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]


def spin_until(executor, predicate, timeout: float, step: float = 0.05) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` s passed; returns it."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step)
    return True


def child_env(env: dict[str, str]) -> dict[str, str]:
    """``env`` with the checkout on PYTHONPATH, so ``python -m hop_ros...`` children import it."""
    env = dict(env)
    parts = [str(ROOT)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p]
    env['PYTHONPATH'] = os.pathsep.join(parts)
    return env


def ramp_genes(n_genes: int = 32) -> np.ndarray:
    """A stand-in pattern: off for the first 6 grid points (flight), then rising to full."""
    genes = np.ones(n_genes)
    genes[:6] = 0.0
    genes[6:9] = (0.25, 0.5, 0.75)
    return genes


def pattern_for(fl: str, fv: str, tmp_path: Path) -> Path:
    """The committed GA pattern of M[fl, fv] if there is one, else a ramp written to tmp_path."""
    from hop_ros.model.activation import Pattern, save_pattern
    from hop_ros.paths import pattern_path

    committed = pattern_path(fl, fv)
    if committed.is_file():
        return committed
    pattern = Pattern(fl=fl, fv=fv, activation=tuple(float(g) for g in ramp_genes()),
                      release_height=1.1, provenance={'kind': 'test ramp'})
    return save_pattern(pattern, tmp_path / f'{fl}_{fv}.yaml')


def offline_sampled_slope(fl: str, fv: str, genes, control_period: float = 1e-3,
                          bracket=(1.0, 1.3), h: float = 1e-3) -> list[tuple[float, float]]:
    """Fixed points (yfix, S) of the sampled single-cycle map in ``bracket``.

    S is the central difference dy1/dy0 at the fixed point with half-width h (the sampled map
    is only piecewise smooth, so a tiny h would measure a sampling step, not the slope).
    """
    from scipy.optimize import brentq

    from hop_ros.model.batch import simulate_cycles

    genes = np.asarray(genes, dtype=float)

    def y1(y0):
        return float(simulate_cycles(fl, fv, genes, np.array([y0]),
                                     control_period=control_period).y1[0])

    ys = np.linspace(bracket[0] + 0.005, bracket[1], 60)
    g = [y1(y) - y for y in ys]
    out = []
    for a, b, ga, gb in zip(ys[:-1], ys[1:], g[:-1], g[1:]):
        if np.isfinite(ga) and np.isfinite(gb) and ga * gb < 0:
            r = brentq(lambda y: y1(y) - y, a, b, xtol=1e-9)
            out.append((r, (y1(r + h) - y1(r - h)) / (2 * h)))
    return out
