"""A damaged chunk in the middle of a bag: info names it, recover keeps every intact chunk, the
reader skips it when asked to (issue 9 row 9)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from _damage import chunk_messages, chunk_spans, cut_summary, flip_inside_chunk
from _msgs import write_test_bag
from hop_ros.bag.errors import BagError
from hop_ros.bag.info import bag_info
from hop_ros.bag.reader import read_bag
from hop_ros.bag.recover import recover_bag

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
DAMAGED = 2  # chunk 3 of 5


@pytest.fixture
def five_chunks(tmp_path):
    """A one-file bag of exactly five chunks; returns (dir, file, per-chunk messages)."""
    path = tmp_path / 'bag'
    # ~1000 state messages of ~120 bytes and their events: 5 chunks of 32 KiB.
    write_test_bag(path, n=1000, chunk_size=32 * 1024, max_chunk_interval=None)
    f = path / 'bag_0.mcap'
    chunks = chunk_messages(f)
    assert len(chunks) == 5, [len(c) for c in chunks]
    return path, f, chunks


def _intact(chunks, damaged=DAMAGED):
    return [m for i, c in enumerate(chunks) if i != damaged for m in c]


def _cli(*args):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, '-m', 'hop_ros.cli', 'bag', *args],
                          capture_output=True, text=True, env=env, timeout=120)


@pytest.mark.parametrize('where', ['data', 'header'])
def test_info_verifies_chunk_crcs_and_names_the_damaged_chunk(five_chunks, where):
    path, f, _ = five_chunks
    start, _ = chunk_spans(f)[DAMAGED]
    flip_inside_chunk(f, DAMAGED, where=where)
    info = bag_info(path)
    damaged = [w for w in info.warnings if 'chunk 3 of 5' in w]
    assert len(damaged) == 1, info.warnings
    assert 'bag_0.mcap' in damaged[0] and f'byte {start}' in damaged[0]
    assert 'hop-ros bag recover' in damaged[0]
    res = _cli('info', str(path))
    assert res.returncode == 0 and 'warning: bag_0.mcap: chunk 3 of 5' in res.stdout, res


@pytest.mark.parametrize('where', ['data', 'header'])
@pytest.mark.parametrize('truncated', [False, True], ids=['with-summary', 'no-summary'])
def test_recover_keeps_every_intact_chunk(five_chunks, where, truncated):
    path, f, chunks = five_chunks
    flip_inside_chunk(f, DAMAGED, where=where)
    if truncated:  # no summary to find chunks by: the scan must resync on the next chunk
        cut_summary(f)
    report = recover_bag(path)
    expected = _intact(chunks)
    assert report.message_count == len(expected), report.lines()
    assert any('chunk 3' in line for line in report.lines()), report.lines()
    got = [m.data for m in read_bag(path)]                 # the strict reader accepts it
    assert sorted(got) == sorted(d for _, d in expected)
    assert bag_info(path).message_count == len(expected)


def test_strict_reader_refuses_but_skip_damaged_reads_every_intact_chunk(five_chunks):
    path, f, chunks = five_chunks
    flip_inside_chunk(f, DAMAGED)
    with pytest.raises(BagError, match='chunk 3 of 5'):
        list(read_bag(path))
    warnings = []
    got = [m.data for m in read_bag(path, skip_damaged=warnings.append)]
    assert sorted(got) == sorted(d for _, d in _intact(chunks))
    assert len(warnings) == 1 and 'chunk 3 of 5' in warnings[0]
    times = [m.log_time_ns for m in read_bag(path, skip_damaged=lambda _w: None)]
    assert times == sorted(times)                          # still in log-time order
