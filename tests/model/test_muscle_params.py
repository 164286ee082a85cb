import math

import pytest

from hop_ros.model import ModelInputError, MuscleLaw, Params, load_params
from hop_ros.model.params import params_from_mapping


@pytest.mark.parametrize('reading,expected', [('literal', 0.637), ('w_absolute', 0.720),
                                              ('touchdown_0.8', 0.8)])
def test_hill_force_length_readings(reading, expected):
    law = MuscleLaw('hill', 'constant', Params(fl_hill_width=reading))
    assert law.fl_factor(1.0) == pytest.approx(expected, abs=5e-4)
    assert law.fl_factor(0.9) == pytest.approx(1.0)


def test_force_velocity_anchor_points():
    hill = MuscleLaw('constant', 'hill')
    assert hill.fv_factor(0.0) == pytest.approx(1.0)
    assert hill.fv_factor(1.0) == pytest.approx(0.5)
    assert hill.fv_factor(-3.5) == pytest.approx(1.5)
    lin = MuscleLaw('linear', 'linear')
    assert lin.fv_factor(-2.0) == pytest.approx(1.5)
    assert lin.fl_factor(0.9) == pytest.approx(1.0)
    assert lin.fl_factor(1.0) == pytest.approx(0.0)


def test_force_and_ground_clamp():
    law = MuscleLaw('constant', 'hill')
    assert law.force(1.0, 0.95, 0.0) == pytest.approx(2500.0)
    assert law.force(1.0, 0.95, 4.0) < 0.0           # beyond vmax the Hill law turns negative
    assert law.ground_force(1.0, 0.95, 4.0) == 0.0    # ... but the leg cannot pull the ground
    unclamped = MuscleLaw('constant', 'hill', Params(ground_clamp=False))
    assert unclamped.ground_force(1.0, 0.95, 4.0) < 0.0


def test_unknown_law_names_the_choices():
    with pytest.raises(ModelInputError, match=r"fl='hil'.*constant, linear, hill"):
        MuscleLaw('hil', 'hill')


def test_params_yaml_and_overrides(tmp_path):
    assert load_params() == Params()
    f = tmp_path / 'p.yaml'
    f.write_text('params:\n  m: 70.0\n  fl_hill_width: literal\n')
    p = load_params(f, g=9.81)
    assert (p.m, p.g, p.fl_hill_width) == (70.0, 9.81, 'literal')


@pytest.mark.parametrize('values,match', [({'m': -1.0}, 'm=-1.0'), ({'vmax': 3.5}, 'vmax=3.5'),
                                          ({'mass': 1.0}, 'unknown parameter'),
                                          ({'fl_hill_width': 'x'}, "fl_hill_width='x'"),
                                          ({'m': 'heavy'}, "m='heavy'"),
                                          ({'g': math.nan}, 'g=nan')])
def test_bad_params_are_named(values, match):
    with pytest.raises(ModelInputError, match=match):
        params_from_mapping(values)
