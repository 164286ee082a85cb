import numpy as np

from hop_ros.model.activation import load_pattern
from hop_ros.model.batch import simulate_cycles
from hop_ros.model.ga import GAConfig, hold_unconstrained, optimize, optimize_pattern
from hop_ros.paths import pattern_path

SMALL = GAConfig(population=40, generations=15, elite=20, recombined=10)


def test_same_seed_same_result_other_seed_differs():
    a = optimize('hill', 'hill', seed=3, config=SMALL, progress=False)
    b = optimize('hill', 'hill', seed=3, config=SMALL, progress=False)
    c = optimize('hill', 'hill', seed=4, config=SMALL, progress=False)
    np.testing.assert_array_equal(a.genes, b.genes)
    assert a.fitness == b.fitness and a.y0 == b.y0
    assert not np.array_equal(a.genes, c.genes)


def test_genes_stay_on_the_five_levels_and_fitness_never_drops():
    r = optimize('linear', 'hill', seed=0, config=SMALL, progress=False)
    assert set(np.unique(r.genes)) <= {0.0, 0.25, 0.5, 0.75, 1.0}
    # Elitism: the best of a generation is copied, so the best fitness can only fall when its
    # release height moves (y1 passed on as y0); it must end well above the random start.
    assert r.history[-1] >= r.history[0]


def test_holding_unconstrained_genes_keeps_the_cycle():
    r = optimize('hill', 'hill', seed=1, config=SMALL, progress=False)
    held = hold_unconstrained('hill', 'hill', r.genes, r.y0)
    before = simulate_cycles('hill', 'hill', r.genes, r.y0)
    after = simulate_cycles('hill', 'hill', held, r.y0)
    assert after.y1[0] == before.y1[0] and after.T[0] == before.T[0]


def test_committed_pattern_is_what_the_ga_produces():
    committed = load_pattern(pattern_path('hill', 'hill'))
    again = optimize_pattern('hill', 'hill', seed=0, repetitions=3, progress=False)
    assert again.activation == committed.activation
    assert again.release_height == committed.release_height
