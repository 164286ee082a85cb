"""metadata.yaml against the files: rosbag2's own metadata record, no YAML anchors, the real
distro, and a bag that stays readable when its metadata.yaml is broken or lies (issue 9 rows 11
and 14, issue 11)."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
import yaml
from mcap.reader import make_reader

from _msgs import TOPICS, write_test_bag
from hop_ros.bag import metadata as md
from hop_ros.bag.info import bag_info
from hop_ros.bag.reader import bag_topics, read_bag

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _cli(*args):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, '-m', 'hop_ros.cli', 'bag', *args],
                          capture_output=True, text=True, env=env, timeout=120)


@pytest.fixture
def bag(tmp_path):
    written = write_test_bag(tmp_path / 'bag', n=300)
    return tmp_path / 'bag', written


# --- rosbag2 fidelity ---------------------------------------------------------------------------

def test_mcap_carries_rosbag2_metadata_record(bag):
    path, written = bag
    with open(path / 'bag_0.mcap', 'rb') as fh:
        records = [m for m in make_reader(fh).iter_metadata() if m.name == 'rosbag2']
    assert records, 'no rosbag2 metadata record'
    last = yaml.safe_load(records[-1].metadata['serialized_metadata'])
    # rosbag2_storage_mcap stores the BagMetadata node itself (no rosbag2_bagfile_information key).
    assert last['version'] == md.VERSION and last['storage_identifier'] == 'mcap'
    assert last['ros_distro'] == md.ros_distro() != ''
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in last['topics_with_message_count']}
    assert counts == {t: len(v) for t, v in written.items()}


def test_a_lone_mcap_reads_its_metadata_record(bag, tmp_path):
    path, _ = bag
    lone = tmp_path / 'elsewhere.mcap'
    lone.write_bytes((path / 'bag_0.mcap').read_bytes())
    info = bag_info(lone)
    assert info.distro == md.ros_distro()
    specs = {s.name: s for s in bag_topics(lone)}
    assert specs['/hopper/apex_event'].offered_qos_profiles[0]['durability'] == 'transient_local'


def test_metadata_yaml_has_no_anchors(tmp_path):
    from hop_ros.bag.writer import BagWriter
    from hop_ros.interfaces import EVENT_QOS
    offered = [md.qos_dict(EVENT_QOS)]
    with BagWriter(tmp_path / 'b') as writer:          # one offer list shared by two topics,
        writer.add_topic('/hopper/apex', 'std_msgs/msg/Float64', offered)   # as a node does
        writer.add_topic('/hopper/apex_event', 'sensor_msgs/msg/JointState', offered)
    text = (tmp_path / 'b' / 'metadata.yaml').read_text()
    assert '&id' not in text and '*id' not in text, text


@pytest.mark.parametrize('env,dists,expected', [
    ({'ROS_DISTRO': 'jazzy'}, {}, 'jazzy'),
    ({}, {'ros-jazzy-rclpy': '7.1.6', 'ros-rclpy': '7.1.6'}, 'jazzy'),
    ({}, {'ros-rclpy': '7.1.6'}, 'jazzy'),
    ({}, {'ros-rclpy': '9.1.2'}, 'kilted'),
    ({}, {'ros-kilted-rclpy': '9.1.2', 'ros-rclpy': '9.1.2'}, 'kilted'),
    ({'ROS_DISTRO': 'kilted'}, {'ros-rclpy': '9.1.2'}, 'kilted'),
    ({}, {}, ''),
])
def test_ros_distro_detection(env, dists, expected):
    assert md.detect_ros_distro(env, dists.get) == expected


def test_ros_distro_is_the_installed_one():
    from importlib.metadata import version
    major = int(version('ros-rclpy').split('.')[0])
    assert md.ros_distro() == {7: 'jazzy', 9: 'kilted'}[major]


# --- row 14: metadata.yaml broken -----------------------------------------------------------------

@pytest.mark.parametrize('content', [None, 'lots', b'', b'\x00\xff\xfe binary \x89'],
                         ids=['message_count-lots', 'unparseable', 'empty', 'binary'])
def test_broken_metadata_falls_back_to_the_files_summary(bag, content):
    path, written = bag
    meta = path / 'metadata.yaml'
    if content is None or content == 'lots':
        text = meta.read_text().replace('message_count: 300', 'message_count: lots', 1)
        if content == 'lots':
            text = 'rosbag2_bagfile_information: {version: [9'
        meta.write_text(text)
    else:
        meta.write_bytes(content)
    info = bag_info(path)
    assert info.message_count == sum(len(v) for v in written.values())
    assert any('metadata.yaml' in w and 'summary' in w for w in info.warnings), info.warnings
    got = [m.data for m in read_bag(path, topics=['/hopper/state'])]
    assert got == written['/hopper/state']
    res = _cli('info', str(path))
    assert res.returncode == 0 and 'warning:' in res.stdout and 'Traceback' not in res.stderr


def test_yaml_alias_bomb_as_metadata_is_refused_fast(bag):
    path, written = bag
    bomb = 'a: &a ["x","x","x","x","x","x","x","x","x"]\n' + ''.join(
        f'{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]\n'
        for p, c in zip('abcdefgh', 'bcdefghi'))
    (path / 'metadata.yaml').write_text(bomb)
    info = bag_info(path)                                  # falls back; never expands it
    assert info.message_count == sum(len(v) for v in written.values())
    assert all(len(w) < 300 for w in info.warnings)


# --- row 11: metadata.yaml's type disagrees with the file's schema -------------------------------

def test_type_mismatch_is_reported_and_the_file_wins(bag):
    path, _ = bag
    meta = path / 'metadata.yaml'
    text = meta.read_text()
    assert 'type: std_msgs/msg/Float64' in text
    meta.write_text(text.replace('type: std_msgs/msg/Float64', 'type: sensor_msgs/msg/Imu'))
    info = bag_info(path)
    apex = next(t for t in info.topics if t.name == '/hopper/apex')
    assert apex.type == 'std_msgs/msg/Float64'             # the schema stored with the data
    warning = [w for w in info.warnings if '/hopper/apex' in w]
    assert len(warning) == 1 and 'sensor_msgs/msg/Imu' in warning[0] and \
        'std_msgs/msg/Float64' in warning[0]
    spec = next(s for s in bag_topics(path) if s.name == '/hopper/apex')
    assert spec.type_name == TOPICS['/hopper/apex'][0]
