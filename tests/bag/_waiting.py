"""Bounded polling for the bag tests (a module of its own: tests/ros has a conftest too)."""

from __future__ import annotations

import time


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
