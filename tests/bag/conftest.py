"""Fixtures of the bag tests: test publishers/subscribers on the test's own domain."""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture
def child_env(spawn):
    """The spawner's environment with this checkout importable by ``python -m hop_ros...``."""
    env = dict(spawn.env)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in env.get('PYTHONPATH', '').split(os.pathsep) if p])
    return env


def wait_for(predicate, timeout: float, step: float = 0.02, spin=None) -> bool:
    """Poll (spinning ``spin`` if given) until ``predicate()``; bounded by ``timeout``."""
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        if spin is not None:
            spin.spin_once(timeout_sec=step)
        else:
            time.sleep(step)
    return True
