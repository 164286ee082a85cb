"""What the benchmarks share: one bounded suite run in a fresh domain, and a CPU hog."""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from hop_ros import rosenv  # noqa: E402


def bench_env() -> dict[str, str]:
    """A fresh domain of its own, on loopback, with this checkout importable."""
    env = rosenv.ros_env(rosenv.pick_domain_id(), override=True)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in env.get('PYTHONPATH', '')
                                                       .split(os.pathsep) if p])
    return env


def run_suite(args: list[str], workdir: Path, timeout: float) -> dict:
    """``python -m hop_ros.suite ARGS``; its summary (or a status saying why there is none)."""
    summary = workdir / f'summary_{time.monotonic_ns()}.json'
    cmd = [sys.executable, '-m', 'hop_ros.suite', *args, '--summary-json', str(summary),
           '--timeout', str(timeout), '-q', '--log-dir', str(workdir / 'logs')]
    proc = rosenv.start(cmd, bench_env(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _, err = proc.communicate(timeout=timeout + 30)
    except subprocess.TimeoutExpired:
        rosenv.stop(proc)
        return {'status': 'bench timeout'}
    if not summary.exists():
        return {'status': f'exit {proc.returncode}: {err.decode(errors="replace")[-300:]}'}
    return json.loads(summary.read_text())


@contextlib.contextmanager
def cpu_hog(enabled: bool = True, bound: float = 3600.0):
    """One core kept busy while the block runs; the hog is bounded in time and ended by PID."""
    if not enabled:
        yield None
        return
    hog = subprocess.Popen(['timeout', '-k', '5', str(bound), sys.executable, '-c',
                            'while True: pass'])
    try:
        yield hog
    finally:
        hog.terminate()
        hog.wait(10)
