"""Fixtures of the bag tests: test publishers/subscribers on the test's own domain."""

from __future__ import annotations

import os
import sys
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
