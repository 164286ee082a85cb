"""Apex pairs, the windowed return-map fit and the perturbation schedule, on known event streams."""

import math

import pytest

from hop_ros.model.apex_pairs import ApexPairs, windowed_fit
from hop_ros.model.perturbation import PerturbationSchedule

YFIX, S = 1.07, -0.4


def linear_map(y: float) -> float:
    return YFIX + S * (y - YFIX)


def test_pairs_start_at_releases_and_never_span_one():
    pairs = ApexPairs()
    assert pairs.add('release', 1.10, 0) is None
    assert pairs.add('apex', 1.05, 10) == (1.10, 1.05, True)
    assert pairs.add('apex', 1.06, 20) == (1.05, 1.06, False)
    assert pairs.add('release', 1.08, 30) is None            # (1.06, 1.08) is no pair
    assert pairs.add('apex', 1.07, 40) == (1.08, 1.07, True)
    assert pairs.y_n == [1.10, 1.05, 1.08] and pairs.perturbed == [True, False, True]


def test_a_clock_that_runs_backwards_starts_a_new_simulation():
    pairs = ApexPairs()
    pairs.add('release', 1.1, 0)
    pairs.add('apex', 1.05, 100)
    assert pairs.add('apex', 1.06, 50) is None                # a new run: no pair across it
    assert pairs.add('apex', 1.07, 60) == (1.06, 1.07, False)


@pytest.mark.parametrize('kind, height', [('bounce', 1.0), ('apex', math.nan)])
def test_bad_events_are_refused(kind, height):
    with pytest.raises(ValueError):
        ApexPairs().add(kind, height, 0)


def test_windowed_fit_needs_perturbed_pairs_inside_the_window():
    pairs = ApexPairs()
    t = 0
    for drop in (1.075, 1.065, 1.072, 1.068):
        pairs.add('release', drop, t)
        pairs.add('apex', linear_map(drop), t + 1)
        t += 2
        assert (windowed_fit(pairs, 4, 0.01) is None) == (len(pairs) < 4)
    est = windowed_fit(pairs, 4, 0.01)
    assert est.S == pytest.approx(S, abs=1e-12) and est.yfix == pytest.approx(YFIX, abs=1e-12)
    # A far drop outside the window does not enter the fit, and does not count.
    pairs.add('release', 1.2, t)
    pairs.add('apex', linear_map(1.2), t + 1)
    assert windowed_fit(pairs, 5, 0.01) is None
    assert windowed_fit(pairs, 5, 0.0).S == pytest.approx(S, abs=1e-12)   # 0: every pair


def run_schedule(every: int, n_apexes: int, start: float = 1.10):
    """Feed the schedule a hopper following the linear map, as the simulator does."""
    schedule = PerturbationSchedule(every, 0.005, 1.0, 1.5)
    drops = []
    schedule.on_event('release', start, 0)
    y, t = start, 0
    for _ in range(n_apexes):
        y, t = linear_map(y), t + 1
        target = schedule.on_event('apex', y, t)
        if target is not None:
            drops.append(target)
            y, t = target, t + 1
            schedule.on_event('release', y, t)
    return drops


def test_schedule_drops_every_k_apexes_alternating_around_the_estimate():
    drops = run_schedule(every=3, n_apexes=30)
    assert len(drops) == 10
    # Before an estimate exists the centre is the triggering apex; after it, the fit's yfix.
    assert all(abs(d - YFIX) < 0.006 for d in drops)
    signs = [math.copysign(1, d - YFIX) for d in drops[4:]]
    assert signs == [(-1) ** i * signs[0] for i in range(len(signs))]
    assert drops[-1] == pytest.approx(YFIX + 0.005 * signs[-1], abs=1e-9)


def test_schedule_is_a_function_of_the_events_alone():
    assert run_schedule(4, 40) == run_schedule(4, 40)
    assert run_schedule(0, 40) == []


def test_targets_stay_in_the_release_range():
    schedule = PerturbationSchedule(1, 0.05, 1.0, 1.1)
    schedule.on_event('release', 1.1, 0)
    assert schedule.on_event('apex', 1.09, 1) == 1.1       # 1.14 clamped
