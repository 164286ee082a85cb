"""Deadline accounting of the simulator's loop: late steps, lateness, reply latency.

Constant work per step (a counter and one histogram bin), so that measuring the loop does not
disturb it; percentiles are read off the histogram (1 µs bins up to 50 ms, exact maximum) only
when a report is made. No ROS import: the simulator turns :meth:`LoopStats.report` into its
diagnostics message and the suite's summary.
"""

from __future__ import annotations

import numpy as np

BIN = 1e-6          # [s] histogram resolution
BINS = 50_000       # 50 ms; slower replies land in the last bin (the maximum stays exact)
PERCENTILES = (50.0, 99.0, 99.9)


class LatencyHistogram:
    """Counts of durations in 1 µs bins, with the exact maximum."""

    def __init__(self) -> None:
        self.counts = np.zeros(BINS + 1, dtype=np.int64)
        self.n = 0
        self.max = 0.0

    def add(self, seconds: float) -> None:
        i = int(seconds / BIN)
        self.counts[i if 0 <= i < BINS else (BINS if i > 0 else 0)] += 1
        self.n += 1
        if seconds > self.max:
            self.max = seconds

    def percentile(self, q: float) -> float | None:
        """The q-th percentile [s] (upper edge of its bin; the maximum for the last bin)."""
        if self.n == 0:
            return None
        i = int(np.searchsorted(np.cumsum(self.counts), q / 100.0 * self.n, side='left'))
        return self.max if i >= BINS else min((i + 1) * BIN, self.max)


class LoopStats:
    """What the simulator's loop reports: steps, late steps, lateness and reply latency.

    A *late* step's answer had not come when the step was due (realtime only; lockstep waits by
    definition). Lateness: how far behind its due wall time a step was integrated (a late
    answer, or the timer firing late). A *held* step used the last force received because its own answer had not come
    within ``max_wait`` of the deadline. A *slip* moves the schedule back when the loop fell too
    far behind to catch up (the process was descheduled, or answers keep coming late):
    simulation time then lags wall time by ``slipped_s`` in all.
    """

    def __init__(self) -> None:
        self.steps = 0
        self.late_steps = 0
        self.held_steps = 0
        self.max_late = 0.0
        self.slips = 0
        self.slipped = 0.0
        self.replies = LatencyHistogram()

    def step(self, late: bool, lateness: float = 0.0, held: bool = False) -> None:
        self.steps += 1
        if late:
            self.late_steps += 1
        if held:
            self.held_steps += 1
        if lateness > self.max_late:
            self.max_late = lateness

    def slip(self, seconds: float) -> None:
        """The schedule moved back by ``seconds`` (too far behind to catch up)."""
        self.slips += 1
        self.slipped += seconds

    def reply(self, latency: float) -> None:
        self.replies.add(latency)

    def report(self) -> dict:
        latency = {f'p{q:g}': self.replies.percentile(q) for q in PERCENTILES}
        latency['max'] = self.replies.max if self.replies.n else None
        latency['n'] = self.replies.n
        return {'steps': self.steps, 'late_steps': self.late_steps,
                'held_steps': self.held_steps,
                'late_fraction': self.late_steps / self.steps if self.steps else 0.0,
                'max_late_s': self.max_late, 'slips': self.slips, 'slipped_s': self.slipped,
                'reply_latency_s': latency}
