"""The `hop-ros` command line: JSON output, and one-line errors with exit status 2."""

import json
import subprocess
import sys

import pytest

from hop_ros.paths import pattern_path


def run(*args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'hop_ros', *args], capture_output=True,
                          text=True, timeout=timeout)


def test_analyze_json():
    r = run('analyze', str(pattern_path('hill', 'hill')), '--json')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    for k in ('yfix', 'S', 'CEL', 'f', 'P', 'fixed_points', 'converges_from'):
        assert k in d
    assert -1 < d['S'] < 0 and d['converges_from']['all']


def test_optimize_writes_a_loadable_pattern(tmp_path):
    out = tmp_path / 'p.yaml'
    r = run('optimize', '--fl', 'hill', '--fv', 'linear', '--seed', '2', '--population', '30',
            '--generations', '5', '--out', str(out))
    assert r.returncode == 0, r.stderr
    r2 = run('analyze', str(out), '--json')
    assert r2.returncode == 0, r2.stderr


def assert_usage_error(r, *needles):
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = [ln for ln in r.stderr.strip().splitlines() if ln.strip()]
    assert 'Traceback' not in r.stderr
    assert len(lines) == 1, r.stderr
    for n in needles:
        assert n in r.stderr, r.stderr


def test_unknown_model_name():
    assert_usage_error(run('optimize', '--fl', 'hil', '--fv', 'hill', '--out', 'x.yaml'),
                       "'hil'", 'constant, linear, hill')


def test_nan_release_height():
    assert_usage_error(run('analyze', str(pattern_path('hill', 'hill')), '--release-height',
                           'nan'), "'nan'", '[1.0, 1.5]')


@pytest.mark.parametrize('text,needles', [
    ('fl: hill\nfv: hill\ngrid_step: 0.025\nactivation: [0.5, 1.5]\nrelease_height: 1.1\n',
     ['activation[1]=1.5', '[0, 1]']),
    ('fl: hill\nfv: hill\ngrid_step: 0.025\nactivation: [0.5, 1.0]\nrelease_height: .nan\n',
     ['release_height=nan', '[1.0, 1.5]']),
    ('fl: hill\nfv: fast\ngrid_step: 0.025\nactivation: [0.5, 1.0]\nrelease_height: 1.1\n',
     ["fv='fast'", 'constant, linear, hill']),
    ('fl: hill\nfv: hill\n', ['missing key(s)']),
    ('{{{ not yaml', ['not valid YAML']),
    ('- just\n- a list\n', ['expected a mapping']),
])
def test_bad_pattern_files(tmp_path, text, needles):
    f = tmp_path / 'bad.yaml'
    f.write_text(text)
    assert_usage_error(run('analyze', str(f)), str(f), *needles)


def test_missing_pattern_file(tmp_path):
    assert_usage_error(run('analyze', str(tmp_path / 'nope.yaml')), 'nope.yaml', 'cannot read')


def test_unwritable_output(tmp_path):
    blocker = tmp_path / 'file'
    blocker.write_text('x')
    assert_usage_error(run('optimize', '--fl', 'hill', '--fv', 'hill', '--population', '8',
                           '--generations', '1', '--out', str(blocker / 'p.yaml')),
                       str(blocker))
