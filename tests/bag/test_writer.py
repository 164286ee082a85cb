"""BagWriter round trip through the mcap reader and mcap-ros2-support (no ROS graph needed)."""

from __future__ import annotations

import pytest
import yaml
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from _msgs import TOPICS, write_test_bag
from hop_ros.bag.errors import BagError
from hop_ros.bag.reader import read_bag
from hop_ros.bag.writer import BagWriter


def _mcap_messages(path):
    with open(path, 'rb') as fh:
        reader = make_reader(fh, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        out = [(s, c, m, d) for s, c, m, d in reader.iter_decoded_messages()]
        return header, reader.get_summary(), out


@pytest.mark.parametrize('compression', ['zstd', 'lz4', 'none'])
def test_round_trip_every_message_and_count(tmp_path, compression):
    written = write_test_bag(tmp_path / 'bag', n=300, compression=compression, chunk_size=4096)
    header, summary, messages = _mcap_messages(tmp_path / 'bag' / 'bag_0.mcap')
    assert header.profile == 'ros2'
    assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
    assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
    assert summary.statistics.chunk_count > 1
    assert {ci.compression for ci in summary.chunk_indexes} == \
        {'' if compression == 'none' else compression}
    got = {t: [m.data for _, c, m, _ in messages if c.topic == t] for t in TOPICS}
    assert got == written
    # Decoded values are the published ones; publish time is the header stamp where there is one.
    for schema, channel, message, decoded in messages:
        if channel.topic == '/hopper/state':
            assert message.publish_time == decoded.header.stamp.sec * 10**9 + \
                decoded.header.stamp.nanosec
            assert decoded.name == ['y', 'ydot']
        elif channel.topic == '/hopper/apex':
            assert message.publish_time == message.log_time
        assert 'offered_qos_profiles' in channel.metadata
        assert channel.metadata['topic_type_hash'].startswith('RIHS01_')
    meta = yaml.safe_load((tmp_path / 'bag' / 'metadata.yaml').read_text())
    info = meta['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in info['topics_with_message_count']}
    assert counts == {t: len(v) for t, v in written.items()}
    assert info['message_count'] == sum(counts.values()) == len(messages)
    assert info['files'][0]['path'] == 'bag_0.mcap'
    tm = info['topics_with_message_count'][1]['topic_metadata']
    assert tm['offered_qos_profiles'][0]['durability'] == 'transient_local'
    assert tm['type_description_hash'].startswith('RIHS01_')


def test_split_by_size_and_duration(tmp_path):
    written = write_test_bag(tmp_path / 'size', n=2000, chunk_size=4096, split_size=16384)
    meta = yaml.safe_load((tmp_path / 'size' / 'metadata.yaml').read_text())
    files = meta['rosbag2_bagfile_information']['relative_file_paths']
    assert len(files) > 2
    assert [m.data for m in read_bag(tmp_path / 'size', topics=['/hopper/state'])] == \
        written['/hopper/state']
    assert sum(f['message_count'] for f in meta['rosbag2_bagfile_information']['files']) == \
        sum(len(v) for v in written.values())
    # 2000 messages 1 ms apart, split every 0.5 s of log time -> 4 files.
    write_test_bag(tmp_path / 'dur', n=2000, split_duration=0.5)
    meta = yaml.safe_load((tmp_path / 'dur' / 'metadata.yaml').read_text())
    assert len(meta['rosbag2_bagfile_information']['files']) == 4


def test_chunks_close_on_age_even_when_idle(tmp_path):
    now = [0.0]
    writer = BagWriter(tmp_path / 'b', max_chunk_interval=1.0, clock=lambda: now[0])
    writer.add_topic('a', 'std_msgs/msg/Float64')
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64
    data = serialize_message(Float64(data=1.0))
    path = tmp_path / 'b' / 'b_0.mcap'
    size0 = path.stat().st_size
    writer.write('a', data, 1)
    assert path.stat().st_size == size0          # still in the open chunk
    now[0] = 0.5
    writer.poll()
    assert path.stat().st_size == size0
    now[0] = 1.0
    writer.poll()                                # idle topic: the timer closes the chunk
    assert path.stat().st_size > size0
    # The file on disk is already readable up to that chunk, before close().
    assert [m.data for m in read_bag(path, allow_truncated=True)] == [data]
    writer.close()


def test_bad_options_and_existing_bag_are_one_line_errors(tmp_path):
    with pytest.raises(BagError, match="compression 'gzip': expected one of zstd, lz4, none"):
        BagWriter(tmp_path / 'x', compression='gzip')
    with pytest.raises(BagError, match='split_size'):
        BagWriter(tmp_path / 'y', split_size=10)
    write_test_bag(tmp_path / 'z', n=10)
    with pytest.raises(BagError, match='already exists'):
        BagWriter(tmp_path / 'z')
    with BagWriter(tmp_path / 'w') as writer:
        writer.add_topic('a', 'std_msgs/msg/Float64')
        with pytest.raises(BagError, match="topic 'b': not added"):
            writer.write('b', b'', 0)
        with pytest.raises(BagError, match='already recorded as std_msgs/msg/Float64'):
            writer.add_topic('a', 'sensor_msgs/msg/JointState')
