"""The analysis functions on maps whose answers are known."""

import math

import numpy as np
import pytest

from hop_ros.model.analysis import (cel, fit_return_map, iterate_map, performance, time_weight)


def test_fit_recovers_a_linear_map():
    x = np.array([1.05, 1.06, 1.07, 1.08, 1.09])
    y = 1.07 + (-0.4) * (x - 1.07)
    est = fit_return_map(x, y)
    assert est.S == pytest.approx(-0.4, abs=1e-12)
    assert est.yfix == pytest.approx(1.07, abs=1e-12)
    assert est.r2 == pytest.approx(1.0) and est.S_stderr == pytest.approx(0.0, abs=1e-9)


def test_fit_reports_uncertainty_and_degenerate_input():
    rng = np.random.default_rng(0)
    x = rng.uniform(1.06, 1.08, 50)
    y = 1.07 - 0.3 * (x - 1.07) + rng.normal(0, 1e-4, x.size)
    est = fit_return_map(x, y)
    assert abs(est.S + 0.3) < 5 * est.S_stderr and est.S_stderr > 0
    flat = fit_return_map([1.07] * 5, [1.07] * 5)         # no perturbation: no slope
    assert math.isnan(flat.S) and flat.spread == 0.0
    assert math.isnan(fit_return_map([1.07], [1.07]).S)


def test_time_weight_and_performance():
    np.testing.assert_allclose(time_weight([0.4, 0.5, 0.6, 1.0]), [1.0, 1.0, 0.8, 0.0])
    assert performance(1.1, 0.6) == pytest.approx(1.1 * 0.8)


def test_conservative_stance_has_cel_one_and_a_damped_one_less():
    # (the two branches are sampled at different compressions: interpolation error ~1e-7)
    assert cel('hill', 'constant', np.ones(32), 1.1) == pytest.approx(1.0, abs=1e-6)
    assert cel('hill', 'hill', np.ones(32), 1.1) < 0.9


def test_iterating_an_identity_map_converges_nowhere_new():
    y0 = np.array([1.02, 1.1, 1.18])
    finals, converged = iterate_map('constant', 'constant', np.ones(32), y0)
    np.testing.assert_allclose(finals, y0, atol=1e-12)
    assert converged.all()      # it stays put: every height is its own fixed point
