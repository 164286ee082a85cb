"""Table 3 under the four readings of its mean pattern: the patterns each reading is made of,
and what each gives for the nine models (the published findings they do or do not give)."""

import math

import numpy as np
import pytest

from hop_ros.model.activation import load_pattern
from hop_ros.model.ga import hold_unconstrained, optimize_pattern
from hop_ros.model.params import Params
from hop_ros.paths import pattern_path
from hop_ros.model.muscle import MODELS, SIX, model_key
from hop_ros.readings import READINGS, max_to_contact_end, reading_dir, verdict
from hop_ros.reproduce import reproduce


@pytest.fixture(scope='module')
def rep():
    return reproduce()


def test_keep_patterns_are_the_committed_ones_before_holding():
    # The keep reading's six files are the same GA runs with the unconstrained genes left alone:
    # holding them gives the committed patterns gene for gene.
    for fl, fv in SIX:
        keep = load_pattern(reading_dir('keep') / f'{fl}_{fv}.yaml')
        hold = load_pattern(pattern_path(fl, fv))
        assert keep.release_height == hold.release_height
        held = hold_unconstrained(fl, fv, keep.genes, keep.release_height)
        np.testing.assert_array_equal(held, hold.genes)
        assert not np.array_equal(keep.genes, hold.genes)


def test_fitness_hop_pattern_is_what_the_ga_gives():
    committed = load_pattern(reading_dir('fitness_hop') / 'hill_hill.yaml')
    again = optimize_pattern('hill', 'hill', seed=0, repetitions=3,
                             params=Params(fitness_height='hop'), progress=False)
    assert again.activation == committed.activation
    assert committed.provenance['fitness_height'] == 'hop'


def test_max_to_contact_end_raises_the_genes_from_take_off_on():
    pat = load_pattern(pattern_path('linear', 'linear'))
    full = max_to_contact_end(pat)
    first = full.provenance['first_gene_set']
    assert first * pat.grid_step >= full.provenance['nominal_takeoff'] > (first - 1) * 0.025
    np.testing.assert_array_equal(full.genes[:first], pat.genes[:first])
    assert np.all(full.genes[first:] == 1.0)
    # The held 0.75 of M[linear,linear] from 375 ms on is what this reading replaces.
    assert pat.genes[15] == 0.75 and full.genes[15] == 1.0


def test_the_json_block_has_the_issue_shape(rep):
    block = rep.to_dict()['table3_readings']
    assert list(block) == list(READINGS)
    for cells in block.values():
        assert list(cells) == [model_key(fl, fv) for fl, fv in MODELS]
        for c in cells.values():
            assert set(c) == {'yfix', 'S', 'stable'} and isinstance(c['stable'], bool)
            assert c['yfix'] is None or isinstance(c['yfix'], float)


def cells(rep, reading):
    return rep.readings[reading].cells()


def test_hold_and_keep_make_the_fv_constant_rows_stable(rep):
    hold, keep = cells(rep, 'hold'), cells(rep, 'keep')
    # hold: three stable fixed points, two of them just above the paper's 1.20 m, so only
    # M[linear,constant] counts as stable in the range; keep: all three stable in range.
    assert hold['M[linear,constant]']['stable'] and 0 < hold['M[linear,constant]']['S'] < 1
    for m in ('M[constant,constant]', 'M[hill,constant]'):
        assert hold[m]['yfix'] > 1.20 and 0 < hold[m]['S'] < 1 and not hold[m]['stable']
    assert all(keep[model_key(fl, 'constant')]['stable'] for fl in ('constant', 'linear',
                                                                    'hill'))


def test_the_two_readings_that_give_the_published_table3(rep):
    full, hop = cells(rep, 'max_to_contact_end'), cells(rep, 'fitness_hop')
    for fl in ('constant', 'linear', 'hill'):
        assert not full[model_key(fl, 'constant')]['stable']
        assert not hop[model_key(fl, 'constant')]['stable']
        assert hop[model_key(fl, 'constant')]['yfix'] is None      # no fixed point at all
    for fl, fv in SIX:
        for reading in READINGS:
            assert cells(rep, reading)[model_key(fl, fv)]['stable'], (reading, fl, fv)
    found = rep.readings_findings()
    assert found['max_to_contact_end']['fv_constant_rows_unstable']
    assert found['max_to_contact_end']['table2_fv_constant_optimum_at_2hz']
    assert found['fitness_hop']['fv_constant_rows_unstable']
    assert not found['fitness_hop']['table2_fv_constant_optimum_at_2hz']
    assert not found['hold']['fv_constant_rows_unstable']


def test_without_the_tail_deficit_heights_climb_into_the_neutral_band(rep):
    # With A = 1 from take-off on, a stance that starts after the ramp (225 ms) is all at A = 1:
    # conservative. That happens from y0 = L0 + g t^2 / 2 = 1.2531 m on.
    band = 1.0 + 0.5 * 10.0 * 0.225 ** 2
    res = rep.readings['max_to_contact_end']
    for fl in ('constant', 'linear', 'hill'):
        k = f'{fl},constant'
        assert res.bands[k] == pytest.approx(band, abs=1.5e-3)
        limits = [y for y in res.table3[k].converges_from['limits'] if y is not None]
        assert min(limits) > 1.24


def test_verdict_needs_a_reached_fixed_point_in_range():
    class A:            # the fields verdict reads, for a map with one stable point at 1.25 m
        fixed_points = [type('F', (), {'y': 1.25, 'S': 0.3})()]
        converges_from = {'limits': [1.25] * 20, 'converged': [True] * 20}
        identity = False
        yfix, S = 1.25, 0.3
    assert verdict(A) == {'yfix': 1.25, 'S': 0.3, 'stable': False}
    A.fixed_points[0].y = A.yfix = 1.15
    A.converges_from = {'limits': [1.15] * 20, 'converged': [True] * 20}
    assert verdict(A)['stable'] is True
    A.converges_from = {'limits': [math.nan] * 20, 'converged': [False] * 20}
    assert verdict(A)['stable'] is False
