"""Hostile input files (issue 9, rows 1-4): a grid step or gene count no cycle needs, an alias
bomb or an oversized file, a binary file. Each is one ModelInputError line from the loader and
one stderr line with exit status 2 from `hop-ros analyze`."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import yaml

from hop_ros.model.activation import (GRID_STEP_RANGE, MAX_GENES, Pattern, activation_at,
                                      load_pattern)
from hop_ros.model.errors import ModelInputError
from hop_ros.model.params import load_params
from hop_ros.paths import pattern_path

MESSAGE_LIMIT = 300   # characters of a "one short line"

# 9 ** 7 = 4.8 million "lol"s from under 400 bytes: the billion-laughs pattern.
BOMB = ''.join(f'{k}: &{k} [{", ".join([f"*{p}"] * 9 if p else ["lol"] * 9)}]\n'
               for k, p in zip('abcdefg', ['', *'abcdef']))
# The same as one flow-style value: all of it lands in the value of one key.
BOMB_VALUE = '[' + ', '.join(f'&{k} [{", ".join([f"*{p}"] * 9 if p else ["lol"] * 9)}]'
                             for k, p in zip('abcdefg', ['', *'abcdef'])) + ']'


def pattern_text(grid_step=0.025, genes=(0.5, 1.0), fl='hill', extra=''):
    return (f'{extra}fl: {fl}\nfv: hill\ngrid_step: {grid_step!r}\n'
            f'activation: [{", ".join(repr(float(g)) for g in genes)}]\nrelease_height: 1.1\n')


def write(tmp_path, text, name='p.yaml'):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return path


def run_cli(*args, timeout=120):
    return subprocess.run([sys.executable, '-m', 'hop_ros', *args], capture_output=True,
                          text=True, timeout=timeout)


def assert_one_line_exit_2(r, *needles):
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'Traceback' not in r.stderr, r.stderr[-2000:]
    assert len(lines[0]) < MESSAGE_LIMIT, lines[0][:400]
    for needle in needles:
        assert needle in lines[0], lines[0]


# -- rows 1 and 2: the grid and the gene count -------------------------------------------------

@pytest.mark.parametrize('grid_step', [1e-20, 1e-300, 1e-6, 1e-5, 5e-4, 0.0, -0.025, 0.5])
def test_grid_step_outside_the_cycle_range_is_refused_at_load(tmp_path, grid_step):
    path = write(tmp_path, pattern_text(grid_step))
    with pytest.raises(ModelInputError) as err:
        load_pattern(path)
    lo, hi = GRID_STEP_RANGE
    assert f'grid_step={grid_step!r}: expected a value in [{lo}, {hi}] s' in str(err.value)


def test_gene_count_is_bounded(tmp_path):
    lo, hi = GRID_STEP_RANGE
    largest = load_pattern(write(tmp_path, pattern_text(lo, np.ones(MAX_GENES))))
    assert len(largest.activation) == MAX_GENES
    with pytest.raises(ModelInputError, match=rf'{MAX_GENES + 1} genes: expected 2 \.\.\. '
                                              rf'{MAX_GENES}'):
        load_pattern(write(tmp_path, pattern_text(lo, np.ones(MAX_GENES + 1)), 'q.yaml'))
    with pytest.raises(ModelInputError, match='expected 2'):
        Pattern('hill', 'hill', (1.0,) * (MAX_GENES + 1), grid_step=hi)


def test_activation_past_the_grid_is_the_last_gene_even_for_a_huge_ratio():
    """The kernel itself never converts t / grid_step to an integer that overflows."""
    genes = np.linspace(0.0, 1.0, 32)
    assert activation_at(genes, 1e-20, 0.3) == 1.0
    assert activation_at(genes, 0.025, 1e300) == 1.0


def test_tiny_grid_step_through_the_cli_is_one_line(tmp_path):
    path = write(tmp_path, pattern_text(1e-20, np.ones(32)))
    assert_one_line_exit_2(run_cli('analyze', str(path)), str(path), 'grid_step=1e-20',
                           'expected a value in')


def test_analyze_of_the_largest_pattern_shows_progress(tmp_path):
    """The finest grid and the most genes: the work is bounded and a bar says where it is."""
    src = load_pattern(pattern_path('hill', 'hill'))
    step = GRID_STEP_RANGE[0]
    genes = [float(activation_at(src.genes, src.grid_step, i * step)) for i in range(MAX_GENES)]
    path = write(tmp_path, pattern_text(step, genes))
    r = run_cli('analyze', str(path), '--json', '--progress', timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    for stage in ('return map', 'fixed points', 'convergence'):
        assert stage in r.stderr, r.stderr[-2000:]
    # The same physics as the committed 25 ms pattern (it is that pattern, resampled).
    assert abs(yaml.safe_load(r.stdout)['yfix'] - 1.0713) < 1e-3


# -- row 3: alias bombs and oversized files ----------------------------------------------------

def test_alias_bomb_pattern_is_refused_with_a_short_line(tmp_path):
    path = write(tmp_path, BOMB + pattern_text(fl='*g'))
    assert len(path.read_bytes()) < 500
    with pytest.raises(ModelInputError) as err:
        load_pattern(path)
    assert 'alias' in str(err.value) and len(str(err.value)) < MESSAGE_LIMIT, str(err.value)[:400]


def test_alias_bomb_params_file_is_refused_with_a_short_line(tmp_path):
    path = write(tmp_path, f'params:\n  L0: {BOMB_VALUE}\n')
    with pytest.raises(ModelInputError) as err:
        load_params(path)
    assert 'alias' in str(err.value) and len(str(err.value)) < MESSAGE_LIMIT, str(err.value)[:400]


def test_oversized_files_are_refused_before_they_are_parsed(tmp_path):
    big = pattern_text(genes=np.ones(200_000))
    path = write(tmp_path, big)
    with pytest.raises(ModelInputError, match='expected a pattern file of at most'):
        load_pattern(path)
    params = write(tmp_path, 'params:\n  L0: 1.0\n' + '#' * 200_000 + '\n', 'params.yaml')
    with pytest.raises(ModelInputError, match='expected a parameter file of at most'):
        load_params(params)


def test_alias_bomb_through_the_cli_is_one_short_line(tmp_path):
    pattern = write(tmp_path, BOMB + 'fl: *g\n')
    assert_one_line_exit_2(run_cli('analyze', str(pattern)), 'alias')
    params = write(tmp_path, f'params:\n  m: {BOMB_VALUE}\n', 'params.yaml')
    assert_one_line_exit_2(run_cli('analyze', str(pattern_path('hill', 'hill')), '--params',
                                   str(params)), 'alias')


def test_benign_aliases_are_read(tmp_path):
    """PyYAML's own dumper writes an anchor and an alias for an object met twice (two equal
    QoS profiles of a bag channel, as other tools write them): what aliases expand to is
    bounded, not aliases as such."""
    from hop_ros.bag.metadata import INFINITE, parse_qos_yaml

    profile = {'history': 'keep_last', 'depth': 10, 'deadline': dict(INFINITE)}
    text = yaml.safe_dump([profile, profile])
    assert '*id001' in text
    assert parse_qos_yaml(text) == [profile, profile]
    params = load_params(write(tmp_path, 'params:\n  K: &x 1.5\n  N: *x\n', 'params.yaml'))
    assert params.K == params.N == 1.5
    with pytest.raises(ModelInputError, match='refers to a collection that contains it'):
        load_pattern(write(tmp_path, pattern_text() + 'provenance: &p {self: *p}\n'))


# -- row 4: binary files -----------------------------------------------------------------------

BINARY = bytes(range(256)) * 4


def test_binary_params_file_is_one_line(tmp_path):
    path = write(tmp_path, BINARY, 'params.bin')
    with pytest.raises(ModelInputError, match='not a text file'):
        load_params(path)
    assert_one_line_exit_2(run_cli('analyze', str(pattern_path('hill', 'hill')), '--params',
                                   str(path)), str(path), 'not a text file')


def test_binary_pattern_file_is_one_line(tmp_path):
    path = write(tmp_path, BINARY, 'pattern.bin')
    assert_one_line_exit_2(run_cli('analyze', str(path)), str(path), 'not a text file')


def test_a_directory_or_fifo_is_not_read(tmp_path):
    import os

    with pytest.raises(ModelInputError, match='not a regular file'):
        load_params(tmp_path)
    fifo = tmp_path / 'fifo.yaml'
    os.mkfifo(fifo)
    with pytest.raises(ModelInputError, match='not a regular file'):   # would block on open
        load_pattern(fifo)


def test_bag_metadata_goes_through_the_same_loader(tmp_path):
    """The other YAML the project reads from users: a bag's metadata.yaml and the QoS text in
    its channels."""
    from hop_ros.bag.errors import BagError
    from hop_ros.bag.metadata import parse_qos_yaml, read_metadata

    (tmp_path / 'metadata.yaml').write_text(f'rosbag2_bagfile_information: {BOMB_VALUE}\n')
    with pytest.raises(BagError, match='alias') as err:
        read_metadata(tmp_path)
    assert len(str(err.value)) < MESSAGE_LIMIT
    assert parse_qos_yaml(f'- {BOMB_VALUE}\n') == []
    assert parse_qos_yaml('- history: keep_last\n  depth: 10\n') == [
        {'history': 'keep_last', 'depth': 10}]
