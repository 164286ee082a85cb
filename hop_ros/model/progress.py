"""Progress bars on stderr for the long computations (GA, seed study, sweeps, analysis, plots).

``enabled``: None shows a bar only on an interactive terminal (quiet in logs, pipes and CI), True
always, False never. tqdm is a convenience: without it there is no bar, never a failure.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence


def bar(total: int, desc: str, enabled: bool | None, **options):
    """A tqdm bar of ``total`` steps, or None where none is to be shown."""
    if enabled is False or total == 0:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, file=sys.stderr, leave=False,
                disable=None if enabled is None else False, dynamic_ncols=True, **options)


class StageBar:
    """A computation in named stages as one bar: the stage, and how far into it."""

    def __init__(self, stages: Sequence[str], desc: str, enabled: bool | None) -> None:
        self._stages = list(stages)
        self._desc = desc
        self._shown = (None, -1.0)
        self._bar = bar(len(self._stages), desc, enabled, bar_format='{desc} {bar}')

    def report(self, stage: str, done: int, total: int) -> None:
        if self._bar is None:
            return
        now = time.monotonic()
        last_stage, last_time = self._shown
        if stage == last_stage and now - last_time < 0.2:   # a terminal redraw costs more
            return
        self._shown = (stage, now)
        self._bar.n = self._stages.index(stage)
        self._bar.set_description_str(f'{self._desc}: {stage}'
                                      + (f' {done}/{total}' if total > 1 else ''), refresh=False)
        self._bar.refresh()

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
