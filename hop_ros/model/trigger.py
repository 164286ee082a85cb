"""What starts the activation pattern: the apex (the paper), the touch-down, or a free clock.

One definition for the offline analysis and the live ``activation_pattern`` node. The pattern is a
function A(s) of a *pattern time* s; a trigger says how s follows the simulation time t:

* ``apex`` (the paper, section 2.4): s = t - t_apex, restarted at every apex (and at a release).
* ``touchdown``: at every touch-down s is set to ``touchdown_time``, the pattern time at which the
  nominal cycle touches down; between touch-downs s runs on with t. The stance therefore always
  sees the same stretch of the pattern, whenever it starts.
* ``clock``: s = (t - t_release) mod ``period``, a free clock with the period of the nominal cycle;
  apexes and touch-downs do not reset it (a release does).

``touchdown_time`` and ``period`` come from one nominal cycle, the apex-triggered periodic hop of
the pattern (:func:`nominal_timing`), so all three triggers share that periodic orbit and differ
only in how a perturbed hop is timed against the pattern.

The compiled functions :func:`pattern_time` and :func:`anchor_after` are the definition; the
integrators (``hopper.cycle_kernel``, ``hopper.sampled_hops_kernel``) and :class:`PatternClock`
all call them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from hop_ros.model.activation import GRID_STEP, activation_at
from hop_ros.model.errors import ModelInputError
from hop_ros.model.events import APEX, EVENT_CODES, EVENT_NAMES, RELEASE, TOUCHDOWN

TRIGGERS = ('apex', 'touchdown', 'clock')
APEX_TRIGGER, TOUCHDOWN_TRIGGER, CLOCK_TRIGGER = 0, 1, 2


@njit(cache=True, nogil=True)
def pattern_time(t, t_anchor, s_anchor, period):
    """Pattern time at simulation time t, given the latest anchor (t_anchor, s_anchor) and the
    clock period (inf unless the clock trigger)."""
    s = s_anchor + (t - t_anchor)
    if period < math.inf:
        s = s - period * math.floor(s / period)
    return s


@njit(cache=True, nogil=True)
def anchor_after(trigger, kind, t, t_anchor, s_anchor, touchdown_time):
    """The anchor (t, s) in force after an event of ``kind`` (events.py codes) at time t.

    A release restarts the pattern for every trigger; an apex restarts it for the apex trigger; a
    touch-down sets it to ``touchdown_time`` for the touch-down trigger; anything else leaves the
    anchor as it is.
    """
    if kind == RELEASE:
        return t, 0.0
    if kind == APEX and trigger == APEX_TRIGGER:
        return t, 0.0
    if kind == TOUCHDOWN and trigger == TOUCHDOWN_TRIGGER:
        return t, touchdown_time
    return t_anchor, s_anchor


def trigger_code(name: str) -> int:
    try:
        return TRIGGERS.index(name)
    except (ValueError, TypeError):
        raise ModelInputError(f'trigger={name!r}: expected one of {", ".join(TRIGGERS)}') from None


@dataclass(frozen=True)
class PatternTiming:
    """How the pattern is timed: the trigger and the two numbers of the nominal cycle it needs.

    touchdown_time: the pattern time [s] set at each touch-down (touchdown trigger);
    period: the clock period [s] (clock trigger); reference_height: the apex height [m] of the
    nominal cycle both were taken from (for the record).
    """

    trigger: str = 'apex'
    touchdown_time: float = math.nan
    period: float = math.inf
    reference_height: float = math.nan

    def __post_init__(self) -> None:
        trigger_code(self.trigger)
        if self.trigger == 'touchdown' and not (math.isfinite(self.touchdown_time)
                                                and self.touchdown_time >= 0.0):
            raise ModelInputError(f'touchdown_time={self.touchdown_time!r}: expected a number '
                                  f'>= 0 s for the touchdown trigger')
        if self.trigger == 'clock' and not (math.isfinite(self.period) and self.period > 0.0):
            raise ModelInputError(f'period={self.period!r}: expected a number > 0 s for the '
                                  f'clock trigger')

    @property
    def code(self) -> int:
        return trigger_code(self.trigger)

    def kernel_args(self) -> tuple[int, float, float]:
        """(trigger code, touchdown time, period) as the compiled kernels take them."""
        td = self.touchdown_time if self.trigger == 'touchdown' else 0.0
        period = self.period if self.trigger == 'clock' else math.inf
        return self.code, float(td), float(period)

    def to_dict(self) -> dict:
        d = {'trigger': self.trigger, 'reference_height': self.reference_height}
        if self.trigger == 'touchdown':
            d['touchdown_time'] = self.touchdown_time
        if self.trigger == 'clock':
            d['period'] = self.period
        return d


APEX_TIMING = PatternTiming()


def nominal_timing(fl: str, fv: str, genes, release_height: float, trigger: str,
                   params=None, *, grid_step: float = GRID_STEP,
                   control_period: float | None = None) -> PatternTiming:
    """The timing of ``trigger`` that keeps the pattern's nominal periodic hop.

    The nominal hop is the apex-triggered one at the pattern's primary fixed point (the one its
    release height leads to, see ``analysis.primary_fixed_point``); without a fixed point, or for a
    map that is the identity, the cycle released from ``release_height``. touchdown_time is that
    cycle's touch-down time after its apex, period its duration.
    """
    from hop_ros.model.analysis import primary_fixed_point
    from hop_ros.model.batch import simulate_cycles
    from hop_ros.model.params import Params

    trigger_code(trigger)
    if trigger == 'apex':
        return APEX_TIMING
    params = params or Params()
    point, _ = primary_fixed_point(fl, fv, genes, release_height, params, grid_step=grid_step,
                                   control_period=control_period)
    y_ref = point.y if point is not None else float(release_height)
    res = simulate_cycles(fl, fv, genes, y_ref, params, grid_step=grid_step,
                          control_period=control_period)
    if not res.ok[0]:
        raise ModelInputError(f'M[{fl},{fv}]: the nominal cycle from {y_ref:.6f} m fails '
                              f'({res.status_names()[0]}): no timing for the {trigger} trigger')
    t_td = math.sqrt(2.0 * (y_ref - params.L0) / params.g)
    if trigger == 'touchdown':
        return PatternTiming('touchdown', touchdown_time=t_td, reference_height=y_ref)
    return PatternTiming('clock', period=float(res.T[0]), reference_height=y_ref)


class PatternClock:
    """The pattern's time and activation at a simulation time, fed with the hop's events.

    API (ROS-free; the live node calls it with times from the simulation clock)::

        clock = PatternClock(timing, genes, grid_step)      # or PatternClock.for_pattern(...)
        clock.event('apex' | 'touchdown' | 'takeoff' | 'release', t, applies_from=None) -> bool
        clock.pattern_time(t) -> float                      # s at simulation time t [s]
        clock.activation(t) -> float                        # A(s(t))
        clock.reset()                                       # as if released at t = 0

    ``event`` records an event at time t; from ``applies_from`` on (default t) it governs the
    pattern time. It returns True if the event moved the pattern's anchor, False if this trigger
    ignores that kind (e.g. an apex under the clock) or the same event (same kind within
    ``match_tol`` seconds) is already known -- so an event both predicted and later announced is
    counted once. A release forgets the events recorded to apply after it (predicted for a hop
    that it ended). A lockstep loop that learns of an event inside step k passes
    ``applies_from = t_{k+1}``: that is exactly what ``hopper.sampled_hops_kernel`` does, so the
    live apex sequence and the offline sampled model agree bit for bit. Before any event the
    pattern runs from t = 0 (a release at 0). The latest ``keep`` anchors are remembered.
    """

    def __init__(self, timing: PatternTiming, genes, grid_step: float = GRID_STEP, *,
                 keep: int = 8, match_tol: float = 2e-9) -> None:
        self.timing = timing
        self.genes = np.ascontiguousarray(np.asarray(genes, dtype=np.float64))
        self.grid_step = float(grid_step)
        self._code, self._td, self._period = timing.kernel_args()
        self._keep = int(keep)
        self._tol = float(match_tol)
        self.reset()

    @classmethod
    def for_pattern(cls, pattern, trigger: str, fl: str | None = None, fv: str | None = None,
                    params=None, **kwargs) -> 'PatternClock':
        """The clock of ``pattern`` (activation.Pattern) on M[fl, fv] (default: the pattern's)
        with the trigger's nominal timing (:func:`nominal_timing` of the continuous model, which
        is what ``hop-ros analyze --trigger`` uses too, also with --control-period)."""
        timing = nominal_timing(fl or pattern.fl, fv or pattern.fv, pattern.genes,
                                pattern.release_height, trigger, params,
                                grid_step=pattern.grid_step)
        return cls(timing, pattern.genes, pattern.grid_step, **kwargs)

    def reset(self) -> None:
        # (applies_from, t_anchor, s_anchor, kind)
        self._anchors: list[tuple[float, float, float, int]] = [(-math.inf, 0.0, 0.0, RELEASE)]

    def _anchor_at(self, t: float) -> tuple[float, float, float, int]:
        best = self._anchors[0]
        for a in self._anchors:
            if a[0] <= t:
                best = a
        return best

    def event(self, kind: str, t: float, applies_from: float | None = None) -> bool:
        code = EVENT_CODES.get(kind)
        if code is None:
            raise ModelInputError(f'event kind {kind!r}: expected one of '
                                  f'{", ".join(EVENT_NAMES.values())}')
        t = float(t)
        start = t if applies_from is None else float(applies_from)
        _, t_a, s_a, _ = self._anchor_at(start)
        new_t, new_s = anchor_after(self._code, code, t, t_a, s_a, self._td)
        if new_t == t_a and new_s == s_a and code != RELEASE:
            return False
        if any(a[3] == code and abs(a[1] - t) <= self._tol for a in self._anchors):
            return False
        if code == RELEASE:
            # The hop ends here: events predicted to govern after it will not happen.
            self._anchors = [a for a in self._anchors if a[0] <= start]
        self._anchors.append((start, new_t, new_s, code))
        self._anchors.sort(key=lambda a: (a[0], a[1]))
        if len(self._anchors) > self._keep:
            del self._anchors[:len(self._anchors) - self._keep]
        return True

    def pattern_time(self, t: float) -> float:
        _, t_a, s_a, _ = self._anchor_at(float(t))
        return float(pattern_time(float(t), t_a, s_a, self._period))

    def activation(self, t: float) -> float:
        return float(activation_at(self.genes, self.grid_step, self.pattern_time(t)))
