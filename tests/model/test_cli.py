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


def test_analyze_clock_trigger_writes_floquet_multipliers(tmp_path):
    out = tmp_path / 'clock.json'
    r = run('analyze', str(pattern_path('hill', 'hill')), '--trigger', 'clock', '--json', str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    assert d['trigger'] == 'clock' and d['timing']['period'] == pytest.approx(0.4996, abs=1e-4)
    mult = d['floquet']['multipliers']
    assert len(mult) == 2 and d['stable'] is False and max(d['floquet']['moduli']) > 1
    apex = json.loads(run('analyze', str(pattern_path('hill', 'hill')), '--json').stdout)
    assert d['checks']['S_apex_from_J'] == pytest.approx(apex['S'], abs=1e-6)
    assert [row['step'] for row in d['floquet']['step_study']] == [1e-3, 1e-4, 1e-5, 1e-6]
    assert 'Floquet multipliers' in r.stdout


def test_analyze_touchdown_trigger_json_to_stdout_and_file(tmp_path):
    r = run('analyze', str(pattern_path('hill', 'hill')), '--trigger', 'touchdown', '--json')
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d['trigger']['trigger'] == 'touchdown' and 0 < d['S'] < 1
    assert d['floquet']['multipliers'][0]['re'] == pytest.approx(d['S'], abs=1e-8)
    out = tmp_path / 'td.json'
    r = run('analyze', str(pattern_path('hill', 'hill')), '--trigger', 'touchdown',
            '--json', str(out))
    assert r.returncode == 0 and json.loads(out.read_text())['S'] == d['S']


def test_sweep_writes_json_and_plot(tmp_path):
    js, png = tmp_path / 's.json', tmp_path / 's.png'
    r = run('sweep', '--fl', 'hill', '--fv', 'linear', '--param', 'µ', '--values', '0.2', '0.25',
            '0.3', '--json', str(js), '--plot', str(png))
    assert r.returncode == 0, r.stderr
    d = json.loads(js.read_text())
    assert d['param'] == 'mu' and [row['value'] for row in d['rows']] == [0.2, 0.25, 0.3]
    assert all(-1 < row['S'] < 0 for row in d['rows'])
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize('args,needles', [
    (['--param', 'speed', '--values', '1'], ["'speed'", 'mu']),
    (['--param', 'vmax', '--values', '-3', '2'], ['vmax=2.0', '< 0']),
    (['--param', 'mu', '--values', 'nan'], ["'nan'", 'finite']),
    (['--param', 'mu'], ['--values', '--linspace']),
    (['--param', 'mu', '--linspace', '0.1', '0.2', '2.5'], ['N=2.5']),
])
def test_sweep_user_errors(args, needles):
    assert_usage_error(run('sweep', '--fl', 'hill', '--fv', 'linear', *args), *needles)


def test_reproduce_writes_the_table3_readings(tmp_path):
    out = tmp_path / 'r.json'
    page = tmp_path / 'docs' / 'results.md'
    r = run('reproduce', '--json', str(out), '--results', str(page), timeout=600)
    assert r.returncode == 0, r.stderr
    d = json.loads(out.read_text())
    readings = d['table3_readings']
    assert set(readings) == {'hold', 'keep', 'max_to_contact_end', 'fitness_hop'}
    assert readings['max_to_contact_end']['M[hill,constant]']['stable'] is False
    assert readings['keep']['M[hill,constant]']['stable'] is True
    assert {c['id'] for c in d['explanations']} >= {'claim2_performance', 'claim4_mean_pattern'}
    text = page.read_text()
    assert 'Claim 4, corrected' in text and 'hop-ros reproduce --json' in text


def test_reproduce_refuses_a_seed_study_of_one_seed():
    assert_usage_error(run('reproduce', '--seeds', '1'), '--seeds 1', '>= 2')
