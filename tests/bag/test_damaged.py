"""Truncated, garbage and missing bags: one-line errors naming the file, the prefix still usable."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from _msgs import write_test_bag
from hop_ros.bag.errors import BagError
from hop_ros.bag.info import bag_info
from hop_ros.bag.reader import read_bag
from hop_ros.bag.recover import recover_bag

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _cli(*args, module='hop_ros.bag.cli'):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, '-m', module, *args], capture_output=True,
                          text=True, env=env, timeout=60)


def _truncate(path, keep: float):
    data = path.read_bytes()
    path.write_bytes(data[:int(len(data) * keep)])
    return data


@pytest.fixture
def bag(tmp_path):
    written = write_test_bag(tmp_path / 'bag', n=1000, chunk_size=4096)
    return tmp_path / 'bag', written


def test_truncated_file_is_refused_with_a_recover_hint(bag):
    path, _ = bag
    _truncate(path / 'bag_0.mcap', 0.6)
    with pytest.raises(BagError) as err:
        list(read_bag(path))
    text = str(err.value)
    assert '\n' not in text
    assert 'bag_0.mcap: truncated' in text and 'hop-ros bag recover' in text
    with pytest.raises(BagError, match='bag_0.mcap: truncated'):
        bag_info(path)


def test_truncated_prefix_is_readable_and_exact(bag):
    path, written = bag
    _truncate(path / 'bag_0.mcap', 0.6)
    prefix = [m.data for m in read_bag(path, topics=['/hopper/state'], allow_truncated=True)]
    assert 0 < len(prefix) < len(written['/hopper/state'])
    assert prefix == written['/hopper/state'][:len(prefix)]
    info = bag_info(path, allow_truncated=True)
    assert info.message_count > 0 and any('readable prefix' in w for w in info.warnings)


@pytest.mark.parametrize('damage', ['garbage', 'empty', 'short', 'middle'])
def test_garbage_is_a_one_line_error(bag, damage):
    path, _ = bag
    f = path / 'bag_0.mcap'
    data = f.read_bytes()
    if damage == 'garbage':
        f.write_bytes(os.urandom(5000))
    elif damage == 'empty':
        f.write_bytes(b'')
    elif damage == 'short':
        f.write_bytes(data[:5])
    else:  # a valid footer but a destroyed chunk in the middle
        mid = len(data) // 2
        f.write_bytes(data[:mid] + bytes(4096) + data[mid + 4096:])
    with pytest.raises(BagError) as err:
        list(read_bag(path))
    assert str(err.value).startswith(str(f)) and '\n' not in str(err.value)


def test_missing_bag_and_bad_metadata(tmp_path):
    with pytest.raises(BagError, match='no such bag directory'):
        list(read_bag(tmp_path / 'nope'))
    (tmp_path / 'empty').mkdir()
    with pytest.raises(BagError, match='no .mcap files'):
        list(read_bag(tmp_path / 'empty'))
    write_test_bag(tmp_path / 'b', n=5)
    (tmp_path / 'b' / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2')
    # An unreadable metadata.yaml no longer hides the intact files: a warning, not an error.
    assert len(list(read_bag(tmp_path / 'b'))) == 5 + 3
    assert any('metadata.yaml: not readable YAML' in w for w in bag_info(tmp_path / 'b').warnings)


def test_cli_info_ok_and_errors_exit_2_without_traceback(bag):
    path, written = bag
    ok = _cli('info', str(path))
    assert ok.returncode == 0, ok.stderr
    assert f'Messages:          {sum(len(v) for v in written.values())}' in ok.stdout
    assert 'Topic: /hopper/state | Type: sensor_msgs/msg/JointState | Count: 1000' in ok.stdout
    _truncate(path / 'bag_0.mcap', 0.5)
    bad = _cli('info', str(path))
    assert bad.returncode == 2
    assert 'Traceback' not in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    assert 'bag_0.mcap' in bad.stderr
    prefix = _cli('info', '--allow-truncated', str(path))
    assert prefix.returncode == 0 and 'readable prefix' in prefix.stdout
    missing = _cli('info', str(path) + '_nope')
    assert missing.returncode == 2 and 'no such bag directory' in missing.stderr


def test_player_refuses_garbage_without_traceback(bag, ros_domain):
    path, _ = bag
    (path / 'bag_0.mcap').write_bytes(os.urandom(3000))
    env = dict(os.environ, PYTHONPATH=ROOT, ROS_DOMAIN_ID=str(ros_domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    res = subprocess.run([sys.executable, '-m', 'hop_ros.nodes.player', str(path)],
                         capture_output=True, text=True, env=env, timeout=60)
    assert res.returncode == 2
    assert 'Traceback' not in res.stderr and 'bag_0.mcap: not an MCAP file' in res.stderr


def test_recover_rebuilds_a_valid_bag_and_keeps_the_original(bag):
    path, written = bag
    original = _truncate(path / 'bag_0.mcap', 0.7)
    damaged = (path / 'bag_0.mcap').read_bytes()
    res = _cli('recover', str(path))
    assert res.returncode == 0, res.stderr
    assert (path / 'bag_0.mcap').read_bytes() == damaged       # original untouched
    assert (path / 'metadata.yaml.bak').exists()
    got = {}
    for m in read_bag(path):                                   # strict read now succeeds
        got.setdefault(m.topic, []).append(m.data)
    for topic, data in got.items():
        assert data == written[topic][:len(data)]              # an exact prefix per topic
    total = sum(len(v) for v in got.values())
    assert 0 < total < sum(len(v) for v in written.values())
    info = bag_info(path)
    assert info.message_count == total and not info.warnings   # metadata.yaml counts agree
    assert len(original) > len(damaged)
    # Recovering again is harmless: the recovered file is complete and kept.
    again = recover_bag(path)
    assert again.message_count == total


def test_recover_run_again_and_again_never_counts_a_message_twice(bag):
    path, _ = bag
    _truncate(path / 'bag_0.mcap', 0.7)
    first = recover_bag(path).message_count
    for _ in range(3):  # each run leaves one more <name>.recoveredN.mcap beside the original
        assert recover_bag(path).message_count == first
        assert sum(1 for _ in read_bag(path)) == first
        assert bag_info(path).message_count == first


@pytest.mark.parametrize('damage', ['chunk', 'summary'])
def test_recover_copies_a_file_with_a_footer_but_a_damaged_chunk_or_summary(bag, damage):
    path, written = bag
    f = path / 'bag_0.mcap'
    data = f.read_bytes()
    at = len(data) // 2 if damage == 'chunk' else len(data) - 400
    damaged = data[:at] + bytes(300) + data[at + 300:]
    f.write_bytes(damaged)
    report = recover_bag(path)                                 # no traceback
    assert report.files[0].problem and report.files[0].used.endswith('.recovered.mcap')
    got = {}
    for m in read_bag(path):                                   # strict read now succeeds
        got.setdefault(m.topic, []).append(m.data)
    for topic, msgs in got.items():                           # in order; only a damaged
        rest = iter(written[topic])                            # chunk's messages are missing
        assert all(any(m == w for w in rest) for m in msgs)
    total = sum(len(v) for v in written.values())
    assert 0 < report.message_count <= total
    if damage == 'summary':                                    # every chunk was intact
        assert report.message_count == total
    assert f.read_bytes() == damaged                           # original untouched
