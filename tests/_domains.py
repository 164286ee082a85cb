"""ROS domain ids for the tests: one per test, never the same in two test processes at once.

A per-process random base, then the next id for every test or module fixture, so two test runs
side by side (or a user's graph on the default domain) almost never hear each other. Under
pytest-xdist each worker takes only the ids of its own residue class (worker k of n: ids with
(id - lo) % n == k), so the workers of one run never share a domain.
"""

from __future__ import annotations

import itertools
import os

from hop_ros import rosenv


def _worker() -> tuple[int, int]:
    name = os.environ.get('PYTEST_XDIST_WORKER', '')
    count = int(os.environ.get('PYTEST_XDIST_WORKER_COUNT', '1') or 1)
    return (int(name[2:]) if name.startswith('gw') else 0), max(1, count)


_LO, _HI = rosenv.DOMAIN_RANGE
_INDEX, _COUNT = _worker()
_SLOTS = (_HI - _LO + 1 - _INDEX + _COUNT - 1) // _COUNT   # ids of this worker's class
_BASE = rosenv.pick_domain_id() % _SLOTS
_COUNTER = itertools.count()


def next_domain() -> int:
    """The next domain id of this test process."""
    return _LO + _INDEX + ((_BASE + next(_COUNTER)) % _SLOTS) * _COUNT
