"""The paper's Tables 2 and 3, from the committed patterns (what `hop-ros reproduce` prints)."""

import numpy as np
import pytest

from hop_ros.model.muscle import MODELS, table_key as key
from hop_ros.reproduce import paper_tables, reproduce


@pytest.fixture(scope='module')
def rep():
    return reproduce()


@pytest.fixture(scope='module')
def paper():
    return paper_tables()


@pytest.mark.parametrize('fl', ['constant', 'linear', 'hill'])
def test_table2_fv_constant_rows(rep, paper, fl):
    ours, theirs = rep.table2[key(fl, 'constant')], paper['table2'][key(fl, 'constant')]
    assert abs(ours.yfix - theirs['yfix']) <= 0.002
    assert ours.CEL == pytest.approx(1.0, abs=1e-3)
    assert ours.f == pytest.approx(2.0, abs=5e-3)


@pytest.mark.parametrize('fl', ['constant', 'linear', 'hill'])
@pytest.mark.parametrize('fv', ['linear', 'hill'])
def test_table2_fv_rows_are_stable_and_at_least_as_good(rep, paper, fl, fv):
    ours, theirs = rep.table2[key(fl, fv)], paper['table2'][key(fl, fv)]
    assert abs(ours.S) < 1 and ours.stable
    assert ours.converges_from['all'], ours.converges_from
    assert ours.converges_from['heights'][0] == 1.01 and ours.converges_from['heights'][-1] == 1.2
    assert ours.P >= theirs['P']
    assert abs(ours.yfix - theirs['yfix']) <= 0.035


@pytest.mark.parametrize('fl', ['constant', 'linear', 'hill'])
def test_hill_fv_more_stable_than_linear_fv(rep, fl):
    assert abs(rep.table2[key(fl, 'hill')].S) < abs(rep.table2[key(fl, 'linear')].S)


def test_full_activation_models_are_indifferent(rep):
    # Where full activation is the optimum (the paper's finding), the map is the identity.
    for fl in ('constant', 'hill'):
        row = rep.table2[key(fl, 'constant')]
        assert row.identity and row.S == 1.0


def test_table3_mean_pattern(rep):
    six = [rep.patterns[key(fl, fv)].genes for fl, fv in MODELS if fv != 'constant']
    np.testing.assert_allclose(rep.mean.genes, np.mean(six, axis=0))
    for fl, fv in MODELS:
        row = rep.table3[key(fl, fv)]
        if fv != 'constant':
            assert row.stable and abs(row.S) < 1
        assert np.isfinite(row.yfix) and len(row.fixed_points) >= 1


def test_model_choices_match_the_reimplementation():
    from hop_ros.reproduce import model_choices

    rows = {r['choice']: r['value'] for r in model_choices()}
    # docs/model.md: 1.1324 m literal, 1.1353 m w alone, 1.1380 m width for Fl(L0) = 0.8.
    assert rows['fl_hill_width=literal'] == pytest.approx(1.1324, abs=2e-4)
    assert rows['fl_hill_width=w_absolute'] == pytest.approx(1.1353, abs=2e-4)
    assert rows['fl_hill_width=touchdown_0.8'] == pytest.approx(1.1380, abs=2e-4)
    # Fitness on y1 puts the Fv-constant optimum at 2 Hz as published; on y1 - L0 it does not.
    assert rows['fitness_height=apex'] == pytest.approx(2.0, abs=1e-6)
    assert rows['fitness_height=hop'] < 1.9
