"""Sensitivity sweeps: each value is the analysis of the model with that parameter."""

import pytest

from hop_ros.model.activation import load_pattern
from hop_ros.model.analysis import analyze_pattern
from hop_ros.model.errors import ModelInputError
from hop_ros.model.params import Params
from hop_ros.paths import pattern_path
from hop_ros.sweep import sweep


def test_each_value_is_the_analysis_with_that_parameter():
    pat = load_pattern(pattern_path('hill', 'linear'))
    r = sweep('hill', 'linear', 'mu', [0.2, 0.25, 0.3], jobs=1, progress=False)
    assert r.values == [0.2, 0.25, 0.3]
    for row in r.rows:
        a = analyze_pattern('hill', 'linear', pat.genes, pat.release_height,
                            Params(mu=row['value']))
        assert (row['S'], row['yfix'], row['CEL'], row['f']) == (a.S, a.yfix, a.CEL, a.f)
    # mu is the linear Fv's damping: it changes S (the Table 1 value is the committed one).
    assert r.rows[0]['S'] != r.rows[2]['S']
    assert r.rows[1]['S'] == analyze_pattern('hill', 'linear', pat.genes,
                                             pat.release_height).S


def test_threads_give_the_same_rows_in_the_same_order():
    values = [-5.0, -4.0, -3.5, -3.0, -2.5]
    serial = sweep('hill', 'hill', 'vmax', values, jobs=1, progress=False)
    threaded = sweep('hill', 'hill', 'vmax', values, jobs=3, progress=False)
    assert threaded.rows == serial.rows


def test_a_parameter_the_model_ignores_changes_nothing():
    # vmax only enters the Hill Fv: on M[hill,linear] every value gives the same S.
    r = sweep('hill', 'linear', 'vmax', [-5.0, -2.0], jobs=1, progress=False)
    assert r.rows[0]['S'] == r.rows[1]['S']


@pytest.mark.parametrize('param,values,needle', [
    ('vmax', [-3.5, 1.0], 'vmax=1.0'),
    ('mu', [0.25, -0.1], 'mu=-0.1'),
    ('speed', [1.0], "'speed'"),
])
def test_bad_values_are_refused_before_anything_runs(param, values, needle):
    with pytest.raises(ModelInputError, match=needle):
        sweep('hill', 'hill', param, values, jobs=1, progress=False)
