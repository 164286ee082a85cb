"""Helpers for the analysis/suite/packaging tests: bounded waits on real rclpy executors."""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RUN_TIMEOUT = 90.0      # [s] a suite runner's own bound (--timeout) in the tests


def run_wait(timeout: float = RUN_TIMEOUT) -> float:
    """How long a test waits for a runner with ``--timeout`` ``timeout``: past its watchdog,
    which dumps its stacks if it hangs beyond its bound."""
    from hop_ros.suite.cli import HANG_MARGIN

    return timeout + HANG_MARGIN + 15


def spin_until(executor, predicate, timeout: float = 30.0, step: float = 0.02) -> bool:
    """Spin ``executor`` until ``predicate()`` is true or ``timeout`` s passed; returns it."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=step)
    return True


def wait_for_text(spawn, proc, text: str, timeout: float, step: float = 0.05) -> bool:
    """Until ``text`` is in the spawned process's output; False on timeout or if it exited. On
    timeout a process still running is aborted, so its output ends with its stacks (a runner
    silent for 90 s beside a busy core showed nothing else)."""
    deadline = time.monotonic() + timeout
    while text not in spawn.output(proc):
        if proc.poll() is not None:
            return text in spawn.output(proc)
        if time.monotonic() > deadline:
            spawn.abort(proc)
            return text in spawn.output(proc)
        time.sleep(step)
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
