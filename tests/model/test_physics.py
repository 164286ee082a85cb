"""Closed-form checks of the integrators, and the compiled path against scipy's solve_ivp."""

import math

import numpy as np
import pytest

from hop_ros.model import Params
from hop_ros.model.batch import sampled_hops, simulate_cycles
from hop_ros.model.hopper import APEX, TAKEOFF, TOUCHDOWN, hold_step, reference_cycle

P = Params()
Y0 = np.linspace(1.01, 1.20, 20)
ONES = np.ones(32)


@pytest.mark.parametrize('fl', ['constant', 'linear', 'hill'])
def test_fv_constant_full_activation_is_conservative(fl):
    res = simulate_cycles(fl, 'constant', ONES, Y0)
    assert res.ok.all()
    np.testing.assert_allclose(res.y1, Y0, rtol=0, atol=1e-9)


def test_constant_constant_cycle_time_closed_form():
    a = P.Fmax / P.m - P.g          # constant stance acceleration
    v = np.sqrt(2 * P.g * (Y0 - P.L0))
    T = 2 * v / P.g + 2 * v / a
    res = simulate_cycles('constant', 'constant', ONES, Y0)
    np.testing.assert_allclose(res.T, T, rtol=0, atol=1e-9)


def test_linear_constant_cycle_time_closed_form():
    # Stance: x = L0 - y obeys x'' = g - w^2 x, a harmonic oscillator about xe = g / w^2.
    w = math.sqrt(P.Fmax * P.k / P.m)
    xe = P.g / w ** 2
    v = np.sqrt(2 * P.g * (Y0 - P.L0))
    phi = np.arctan2(-v / w, -xe)        # x - xe = R cos(w t + phi), x(0) = 0, x'(0) = v
    t_stance = -2 * phi / w
    T = 2 * v / P.g + t_stance
    res = simulate_cycles('linear', 'constant', ONES, Y0)
    np.testing.assert_allclose(res.T, T, rtol=0, atol=1e-9)


@pytest.mark.parametrize('fl', ['constant', 'linear', 'hill'])
@pytest.mark.parametrize('fv', ['constant', 'linear', 'hill'])
def test_compiled_path_matches_solve_ivp(fl, fv):
    rng = np.random.default_rng(7)
    levels = np.array([0, 0.25, 0.5, 0.75, 1.0])
    for i in range(3):
        genes = levels[rng.integers(0, 5, 32)]
        genes[:3] = 0.0
        genes[9:] = 1.0
        y0 = 1.03 + 0.05 * i
        fast = simulate_cycles(fl, fv, genes, y0)
        status, y1, T = reference_cycle(fl, fv, genes, y0)
        assert fast.status[0] == status
        if status == 0:
            assert abs(fast.y1[0] - y1) < 1e-7
            assert abs(fast.T[0] - T) < 1e-7


def test_batch_broadcasts_and_reports_failures():
    genes = np.zeros(32)                       # no force at all: the leg collapses
    res = simulate_cycles('hill', 'hill', genes, [1.05, 1.1])
    assert list(res.status_names()) == ['collapse', 'collapse']
    assert np.isnan(res.y1).all()
    bad = simulate_cycles('hill', 'hill', ONES, [0.9, np.nan])
    assert list(bad.status_names()) == ['bad release height'] * 2


def test_hold_step_events_are_exact():
    ev = np.empty((4, 4))
    # Falling from 1 mm above the leg, no force: touch-down after sqrt(2 h / g).
    y, v, n = hold_step(1.001, 0.0, 0.0, 0.05, P.as_array(), ev)
    assert n == 1 and ev[0, 0] == TOUCHDOWN
    assert ev[0, 1] == pytest.approx(math.sqrt(2 * 0.001 / P.g), abs=1e-15)
    # Rising through take-off to the apex inside one period.
    y, v, n = hold_step(P.L0 - 1e-4, 1.0, 2000.0, 0.2, P.as_array(), ev)
    assert [ev[i, 0] for i in range(n)][:2] == [TAKEOFF, APEX]
    v_to = ev[0, 3]
    assert ev[1, 2] == pytest.approx(P.L0 + v_to ** 2 / (2 * P.g), abs=1e-14)


def test_sampled_mode_converges_to_continuous():
    from hop_ros.paths import pattern_path
    from hop_ros.model.activation import load_pattern

    pat = load_pattern(pattern_path('hill', 'hill'))
    cont = simulate_cycles('hill', 'hill', pat.genes, pat.release_height).y1[0]
    diffs = [abs(simulate_cycles('hill', 'hill', pat.genes, pat.release_height,
                                 control_period=ts).y1[0] - cont) for ts in (1e-3, 5e-4, 1e-4)]
    assert diffs[0] > diffs[1] > diffs[2]
    assert diffs[0] < 5e-3 and diffs[2] < 5e-4


def test_sampled_hops_full_activation_stays_put():
    apex, times = sampled_hops('constant', 'constant', ONES, 1.1, 10, 1e-3)
    assert apex.size == 10
    np.testing.assert_allclose(apex, 1.1, atol=1e-12)
    assert np.all(np.diff(times) > 0)
