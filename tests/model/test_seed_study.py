"""The seed study: GA runs per seed, the committed pattern among them, and the ordering test."""

import math

import numpy as np
import pytest

from hop_ros.model.activation import load_pattern
from hop_ros.model.analysis import analyze_pattern
from hop_ros.paths import pattern_path
from hop_ros.model.muscle import SIX, model_key
from hop_ros.reproduce import reproduce
from hop_ros.seed_study import SeedStudy, ordering, ranges, run_seed_study, table3_per_seed


def test_the_committed_pattern_is_one_of_the_seeds():
    # M[hill,hill]'s committed pattern is the best of seeds 0, 1, 2: seed 1.
    committed = load_pattern(pattern_path('hill', 'hill'))
    seed = committed.provenance['seed']
    study = run_seed_study([seed], models=[('hill', 'hill')], progress=False)
    a = analyze_pattern('hill', 'hill', committed.genes, committed.release_height)
    assert study.S['M[hill,hill]'][0] == a.S and study.yfix['M[hill,hill]'][0] == a.yfix
    # The GA history: after 100 generations the best individual is the run's result.
    assert study.f_at['M[hill,hill]'][100][0] == pytest.approx(
        1.0 / committed.provenance['T'], abs=1e-6)
    block = study.to_json()
    assert list(block) == ['M[hill,hill]'] and set(block['M[hill,hill]']) == {'S', 'yfix', 'P'}


def synthetic(hill, linear, fl='hill'):
    s = SeedStudy(seeds=list(range(len(hill))))
    for fv, values in (('hill', hill), ('linear', linear)):
        k = f'M[{fl},{fv}]'
        s.S[k] = list(values)
        s.yfix[k] = [1.1] * len(values)
        s.P[k] = [1.1] * len(values)
        s.f[k] = [2.0] * len(values)
        s.stable[k] = [True] * len(values)
    return s


def test_ordering_test_sees_disjoint_ranges():
    o = ordering(synthetic(-np.linspace(0.2, 0.3, 20), -np.linspace(0.5, 0.9, 20)))['hill']
    assert o['U'] == 0 and o['p_value'] < 1e-10 and not o['ranges_overlap']   # 1 / C(40, 20)
    assert o['hill_more_stable'] and o['P_hill_smaller'] == 1.0


def test_ordering_test_does_not_invent_an_order():
    rng = np.random.default_rng(3)
    same = -rng.uniform(0.2, 0.8, 40)
    o = ordering(synthetic(same[:20], same[20:]))['hill']
    assert o['ranges_overlap'] and o['p_value'] > 0.01 and not o['hill_more_stable']
    # The sign of S does not matter, |S| does: an S of +0.1 is more stable than -0.6.
    o = ordering(synthetic([0.1] * 5 + [-0.1] * 5, [-0.6] * 10))['hill']
    assert o['hill_more_stable']
    # And the reverse order is not reported as Hill more stable.
    o = ordering(synthetic(-np.linspace(0.5, 0.9, 20), -np.linspace(0.2, 0.3, 20)))['hill']
    assert o['p_value'] > 0.99 and not o['hill_more_stable']


def test_ranges_skip_failed_seeds():
    s = synthetic([-0.2, math.nan, -0.3], [-0.5, -0.6, -0.7])
    r = ranges(s)['M[hill,hill]']
    assert (r['S_min'], r['S_max']) == (-0.3, -0.2)


def test_table3_per_seed_is_table3_of_that_seeds_patterns():
    # One "seed" whose six patterns are the committed ones: its Table 3 is the hold reading.
    study = SeedStudy(seeds=[0])
    study.patterns = {model_key(fl, fv): [load_pattern(pattern_path(fl, fv))] for fl, fv in SIX}
    per = table3_per_seed(study)
    hold = reproduce().readings['hold'].cells()
    for k, cell in hold.items():
        assert per[k] == {'S': [cell['S']], 'yfix': [cell['yfix']], 'stable': [cell['stable']]}
