"""Apex pairs of a running hopper and the local return-map fit the live analysis publishes.

A stream of events (``apex`` and ``release``, each with a height and a simulation time) becomes
pairs (y_n, y_n+1): a release starts a new chain, so (previous apex, release) is never a pair and
(release, next apex) is one, a *perturbed* pair. The fit is the straight line through the pairs
near the fixed point (:func:`windowed_fit`). The analysis node, the simulator's perturbation
schedule and the suite's observer all use this, so they agree on every pair and estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hop_ros.model.analysis import ReturnMapEstimate, fit_return_map

APEX, RELEASE = 'apex', 'release'
# Refitting inside the window around the current fixed point settles in a few rounds (the window
# moves by much less than its width).
WINDOW_ITERATIONS = 3
# The analysis node's defaults (its parameters min_pairs and fit_halfwidth; hop-ros plot's too).
MIN_PAIRS = 4
FIT_HALFWIDTH = 0.01      # [m]


@dataclass
class ApexPairs:
    """The pairs formed so far; feed every event to :meth:`add` in order."""

    y_n: list[float] = field(default_factory=list)
    y_next: list[float] = field(default_factory=list)
    perturbed: list[bool] = field(default_factory=list)
    _previous: tuple[float, bool] | None = None     # (height, is_release) of the chain's last
    last_stamp_ns: int | None = None

    def add(self, kind: str, height: float, stamp_ns: int) -> tuple[float, float, bool] | None:
        """Take one event; returns the pair it completes (y_n, y_next, perturbed), if any.

        A simulation time that runs backwards means a new simulation: no pair spans it.
        """
        if kind not in (APEX, RELEASE) or not math.isfinite(height):
            raise ValueError(f'event {kind!r} at {height!r}: expected apex or release with a '
                             f'finite height')
        if self.last_stamp_ns is not None and stamp_ns < self.last_stamp_ns:
            self._previous = None
        self.last_stamp_ns = stamp_ns
        if kind == RELEASE:
            self._previous = (height, True)
            return None
        pair = None
        if self._previous is not None:
            y_n, from_release = self._previous
            self.y_n.append(y_n)
            self.y_next.append(height)
            self.perturbed.append(from_release)
            pair = (y_n, height, from_release)
        self._previous = (height, False)
        return pair

    def __len__(self) -> int:
        return len(self.y_n)


def windowed_fit(pairs: ApexPairs, min_pairs: int, halfwidth: float) -> ReturnMapEstimate | None:
    """The return-map fit through the pairs within ``halfwidth`` of the fixed point, or None.

    None until ``min_pairs`` perturbed pairs lie inside the window (and at least 3 pairs in
    all): the map is only locally linear, and S is its slope at the fixed point. ``halfwidth``
    0 fits every pair.
    """
    x = np.asarray(pairs.y_n, dtype=float)
    y = np.asarray(pairs.y_next, dtype=float)
    perturbed = np.asarray(pairs.perturbed, dtype=bool)
    if int(perturbed.sum()) < min_pairs:
        return None
    est = fit_return_map(x, y)
    if halfwidth > 0.0:
        for _ in range(WINDOW_ITERATIONS):
            if not math.isfinite(est.yfix):
                return None
            inside = np.abs(x - est.yfix) <= halfwidth
            if int((inside & perturbed).sum()) < min_pairs or inside.sum() < 3:
                return None
            est = fit_return_map(x[inside], y[inside])
    if not (math.isfinite(est.S) and math.isfinite(est.yfix)):
        return None
    return est
