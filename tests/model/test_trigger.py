"""Pattern triggers (apex, touch-down, clock): the kernels' timing, the clock's Floquet
multipliers, and the PatternClock the live node will call."""

import math

import numpy as np
import pytest

from hop_ros.model import MuscleLaw, Params
from hop_ros.model.activation import load_pattern
from hop_ros.model.analysis import analyze_pattern
from hop_ros.model.batch import sampled_hops, simulate_cycles
from hop_ros.model.errors import ModelInputError
from hop_ros.model.events import APEX, EVENT_NAMES
from hop_ros.model.floquet import analyze_clock, clock_map, height_map_multiplier
from hop_ros.model.hopper import hold_step
from hop_ros.model.trigger import PatternClock, PatternTiming, nominal_timing
from hop_ros.paths import pattern_path, patterns_dir

G, L0 = 10.0, 1.0


def t_touchdown(y0):
    return math.sqrt(2 * (y0 - L0) / G)


@pytest.fixture(scope='module')
def hill_hill():
    return load_pattern(pattern_path('hill', 'hill'))


def test_touchdown_trigger_is_a_shift_of_the_pattern(hill_hill):
    # Reset to pattern time s* at touch-down: from a height whose touch-down comes exactly one
    # grid step before s*, the stance sees the pattern one gene ahead -- the apex-triggered cycle
    # of the genes shifted by one.
    genes = hill_hill.genes
    s_star = t_touchdown(1.12)
    y0 = L0 + 0.5 * G * (s_star - 0.025) ** 2
    timing = PatternTiming('touchdown', touchdown_time=s_star)
    td = simulate_cycles('hill', 'hill', genes, y0, timing=timing)
    shifted = simulate_cycles('hill', 'hill', np.r_[genes[1:], genes[-1]], y0)
    apex = simulate_cycles('hill', 'hill', genes, y0)
    assert td.ok[0] and td.y1[0] == pytest.approx(shifted.y1[0], abs=1e-12)
    assert td.T[0] == pytest.approx(shifted.T[0], abs=1e-12)
    assert abs(td.y1[0] - apex.y1[0]) > 1e-4        # the trigger does change the cycle
    # ... and from the reference height itself it is the apex-triggered cycle, bit for bit.
    same = simulate_cycles('hill', 'hill', genes, 1.12, timing=timing)
    assert same.y1[0] == simulate_cycles('hill', 'hill', genes, 1.12).y1[0]


def test_clock_phase_and_wrap(hill_hill):
    genes = hill_hill.genes
    # Phase 25 ms at the apex = the pattern one gene ahead.
    timing = PatternTiming('clock', period=0.5)
    clk = simulate_cycles('hill', 'hill', genes, 1.08, timing=timing, phase=0.025)
    shifted = simulate_cycles('hill', 'hill', np.r_[genes[1:], genes[-1]], 1.08)
    assert clk.y1[0] == pytest.approx(shifted.y1[0], abs=1e-12)
    # A period shorter than the stance's end wraps inside the stance: with P = 8 grid steps and
    # genes[8] == genes[0] the periodic pattern is the grid pattern genes[i mod 8].
    base = np.array([0.25, 0.25, 0.25, 0.25, 0.5, 1.0, 1.0, 0.75])
    genes = np.r_[base, base[:1], np.ones(23)]
    unrolled = base[np.arange(32) % 8]
    wrapped = simulate_cycles('hill', 'hill', genes, 1.05,
                              timing=PatternTiming('clock', period=0.2))
    ref = simulate_cycles('hill', 'hill', unrolled, 1.05)
    plain = simulate_cycles('hill', 'hill', genes, 1.05)
    assert ref.t_td[0] < 0.2 < ref.t_to[0]            # the stance does cross the wrap
    assert wrapped.y1[0] == pytest.approx(ref.y1[0], abs=1e-12)
    assert abs(plain.y1[0] - ref.y1[0]) > 1e-4


def test_the_apex_trigger_single_multiplier_is_S(hill_hill):
    a = analyze_pattern('hill', 'hill', hill_hill.genes, hill_hill.release_height)
    m = height_map_multiplier('hill', 'hill', hill_hill.genes, a.yfix)
    assert len(m.values) == 1 and m.values[0].imag == 0.0
    assert m.values[0].real == pytest.approx(a.S, abs=1e-9)
    # The step study: 1e-4 and 1e-6 agree with 1e-5 to well below the digits we report.
    assert m.spread < 1e-5


@pytest.mark.parametrize('fl,fv', [('hill', 'hill'), ('constant', 'linear')])
def test_clock_jacobian_reproduces_the_other_triggers(fl, fv):
    pat = load_pattern(pattern_path(fl, fv))
    apex = analyze_pattern(fl, fv, pat.genes, pat.release_height)
    td_timing = nominal_timing(fl, fv, pat.genes, pat.release_height, 'touchdown')
    td = analyze_pattern(fl, fv, pat.genes, pat.release_height, timing=td_timing)
    clock = analyze_clock(fl, fv, pat.genes,
                          nominal_timing(fl, fv, pat.genes, pat.release_height, 'clock'),
                          phase_points=1)
    # All three triggers share the nominal orbit.
    assert td.yfix == pytest.approx(apex.yfix, abs=1e-9)
    assert clock.fixed_point[0] == pytest.approx(apex.yfix, abs=1e-9)
    assert abs(clock.fixed_point[1]) < 1e-9
    assert clock.checks['S_apex_from_J'] == pytest.approx(apex.S, abs=1e-6)
    assert clock.checks['S_touchdown_from_J'] == pytest.approx(td.S, abs=1e-5)
    assert abs(td.S - apex.S) > 0.1                   # and the triggers do differ


def test_clock_multipliers_predict_how_a_perturbation_grows(hill_hill):
    timing = nominal_timing('hill', 'hill', hill_hill.genes, hill_hill.release_height, 'clock')
    c = analyze_clock('hill', 'hill', hill_hill.genes, timing, phase_points=1)
    lam = c.multipliers.values[0]
    assert abs(lam.imag) < 1e-12 and lam.real < -1        # unstable on the clock
    y, ph = np.array([c.fixed_point[0] + 1e-9]), np.array([0.0])
    dev = []
    for _ in range(8):
        y, ph = clock_map('hill', 'hill', hill_hill.genes, timing, y, ph)
        dev.append(math.hypot(y[0] - c.fixed_point[0], ph[0]))
    ratios = [b / a for a, b in zip(dev[3:], dev[4:])]
    assert ratios == pytest.approx([abs(lam)] * len(ratios), rel=0.02)
    assert not c.stable and not c.converges_from['any']


def test_fv_constant_clock_map_preserves_area_and_hill_fv_contracts():
    mean = load_pattern(patterns_dir() / 'mean.yaml')
    dets = {}
    for fv in ('constant', 'hill'):
        timing = nominal_timing('hill', fv, mean.genes, mean.release_height, 'clock')
        c = analyze_clock('hill', fv, mean.genes, timing, phase_points=1)
        J = np.array(c.multipliers.jacobian)
        dets[fv] = float(np.linalg.det(J))
    # A periodically forced conservative stance: the apex map preserves area (Liouville), so no
    # Fv-constant model can be asymptotically stable on the clock; the Hill Fv dissipates.
    assert dets['constant'] == pytest.approx(1.0, abs=1e-5)
    assert dets['hill'] < 0.5


def lockstep_with_clock(fl, fv, genes, y0, Ts, n_hops, timing, params=None):
    """The live loop in plain Python: PatternClock fed with hold_step's events (what the
    activation_pattern node does), the actuator's force law, the simulator's held-force step."""
    params = params or Params()
    p = params.as_array()
    law = MuscleLaw(fl, fv, params)
    clock = PatternClock(timing, genes)
    ev = np.empty((4, 4))
    y, v, apexes = y0, 0.0, []
    for k in range(int(4 * n_hops / Ts)):
        t_k = k * Ts
        F = law.force(clock.activation(t_k), y, v)
        y, v, n = hold_step(y, v, F, Ts, p, ev)
        for i in range(n):
            clock.event(EVENT_NAMES[int(ev[i, 0])], t_k + ev[i, 1], applies_from=(k + 1) * Ts)
            if ev[i, 0] == APEX:
                apexes.append(ev[i, 2])
        if len(apexes) == n_hops:
            break
    return np.array(apexes)


@pytest.mark.parametrize('trigger', ['apex', 'touchdown', 'clock'])
def test_pattern_clock_is_the_offline_definition(hill_hill, trigger):
    timing = nominal_timing('hill', 'hill', hill_hill.genes, hill_hill.release_height, trigger)
    live = lockstep_with_clock('hill', 'hill', hill_hill.genes, 1.09, 1e-3, 6, timing)
    offline, _ = sampled_hops('hill', 'hill', hill_hill.genes, 1.09, 6, 1e-3, timing=timing)
    assert live.size == 6
    np.testing.assert_array_equal(live, offline)


def test_pattern_clock_events():
    genes = np.linspace(0, 1, 32)
    td = PatternClock(PatternTiming('touchdown', touchdown_time=0.1), genes)
    assert td.pattern_time(0.05) == 0.05                       # from the release at t = 0
    assert td.event('apex', 0.02) is False                     # not this trigger's event
    assert td.event('touchdown', 0.3, applies_from=0.301) is True
    assert td.event('touchdown', 0.3 + 1e-10) is False         # announced after predicted
    assert td.pattern_time(0.3005) == pytest.approx(0.3005)    # before it applies
    assert td.pattern_time(0.35) == pytest.approx(0.15)
    assert td.event('release', 0.5) is True
    assert td.pattern_time(0.6) == pytest.approx(0.1)
    # A touch-down predicted ahead of a release that then came first never happens.
    assert td.event('touchdown', 0.85, applies_from=0.851) is True
    assert td.event('release', 0.7) is True
    assert td.pattern_time(0.9) == pytest.approx(0.2)
    clock = PatternClock(PatternTiming('clock', period=0.5), genes)
    assert clock.event('apex', 0.45) is False and clock.event('touchdown', 0.6) is False
    assert clock.pattern_time(1.2) == pytest.approx(0.2)
    assert clock.activation(1.2) == pytest.approx(np.interp(0.2, np.arange(32) * 0.025, genes))
    with pytest.raises(ModelInputError, match="'bounce'"):
        clock.event('bounce', 1.0)


@pytest.mark.parametrize('kwargs,needle', [
    ({'trigger': 'bounce'}, "trigger='bounce'"),
    ({'trigger': 'touchdown'}, 'touchdown_time=nan'),
    ({'trigger': 'clock', 'period': -1.0}, 'period=-1.0'),
])
def test_bad_timing_is_one_clear_error(kwargs, needle):
    with pytest.raises(ModelInputError, match=needle):
        PatternTiming(**kwargs)


def test_sampled_model_under_the_touchdown_trigger(hill_hill):
    # What a live run with trigger=touchdown is compared with: the sampled model (1 kHz) with the
    # continuous model's nominal timing, which PatternClock.for_pattern also uses.
    clock = PatternClock.for_pattern(hill_hill, 'touchdown')
    cont = analyze_pattern('hill', 'hill', hill_hill.genes, hill_hill.release_height,
                           timing=clock.timing)
    samp = analyze_pattern('hill', 'hill', hill_hill.genes, hill_hill.release_height,
                           control_period=1e-3, timing=clock.timing)
    assert clock.timing.touchdown_time == pytest.approx(t_touchdown(cont.yfix), abs=1e-12)
    assert samp.stable and samp.S == pytest.approx(cont.S, abs=0.01)
    assert samp.yfix == pytest.approx(cont.yfix, abs=2e-3) and samp.yfix != cont.yfix
