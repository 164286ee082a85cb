"""The rules every recording node shares (hop_ros.bag.recording) and the recorder's duplicate
filter (hop_ros.bag.duplicates), without a ROS graph."""

from __future__ import annotations

import random

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from hop_ros.bag.reader import bag_topics, read_bag
from hop_ros.bag.recording import Recording, absolute_topic, receive_time_ns
from hop_ros.interfaces import APEX_TOPIC, EVENT_QOS, TOPIC_TYPES
from hop_ros.bag.duplicates import RecentSamples, Samples, WriterSeqs


@pytest.mark.parametrize('name,namespace,expected', [
    ('hopper/apex', '/', '/hopper/apex'),
    ('hopper/apex', '', '/hopper/apex'),
    ('hopper/apex', '/leg2', '/leg2/hopper/apex'),
    ('hopper/apex', '/leg2/', '/leg2/hopper/apex'),
    ('/clock', '/leg2', '/clock'),
])
def test_absolute_topic(name, namespace, expected):
    assert absolute_topic(name, namespace) == expected


def test_log_time_is_the_reception_time():
    assert receive_time_ns({'received_timestamp': 123, 'source_timestamp': 5}) == 123
    before = receive_time_ns()
    assert abs(receive_time_ns(None) - before) < 10**9   # wall clock, not a ROS clock


def test_a_node_recording_relative_names_gets_the_recorders_layout(tmp_path):
    """What the analysis node does: relative names in, absolute names and event QoS out."""
    rec = Recording(tmp_path / 'apex', namespace='/')
    assert rec.add_topic(APEX_TOPIC, TOPIC_TYPES[APEX_TOPIC], EVENT_QOS) == '/hopper/apex'
    data = serialize_message(Float64(data=1.25))
    rec.write(APEX_TOPIC, data, {'received_timestamp': 1_700_000_000_000_000_001})
    rec.close()
    [msg] = list(read_bag(tmp_path / 'apex'))
    assert (msg.topic, msg.log_time_ns, msg.decode().data) == \
        ('/hopper/apex', 1_700_000_000_000_000_001, 1.25)
    [spec] = bag_topics(tmp_path / 'apex')
    assert spec.offered_qos_profiles[0]['durability'] == 'transient_local'
    assert spec.offered_qos_profiles[0]['depth'] == EVENT_QOS.depth


def test_duplicate_filter_matches_a_set(monkeypatch):
    """Two readers deliver one writer's samples, each in order but interleaved: every sequence
    number is taken once. A seeded generator of such interleavings, checked against a set."""
    monkeypatch.setattr(WriterSeqs, 'MAX_INTERVALS', 10**9)  # the cap is tested below
    for trial in range(300):
        rng = random.Random(trial)
        n = rng.randint(1, 500)
        live = list(range(rng.randint(1, n), n + 1))            # a volatile reader: a suffix
        history = [s for s in range(1, n + 1) if rng.random() > 0.1]  # a durable one, with gaps
        streams = [iter(live), iter(history)]
        seen, ref, out = WriterSeqs(), set(), []
        while streams:
            stream = rng.choice(streams)
            seq = next(stream, None)
            if seq is None:
                streams.remove(stream)
                continue
            new = seen.add(seq)
            assert new == (seq not in ref), (trial, seq)
            if new:
                out.append(seq)
            ref.add(seq)
        assert sorted(out) == sorted(ref) and len(out) == len(set(out))


def test_duplicate_filter_memory_is_bounded():
    seen = WriterSeqs()
    for seq in range(0, 100_000, 2):                           # every other sample lost
        assert seen.add(seq)
    assert len(seen.lo) <= WriterSeqs.MAX_INTERVALS
    assert not seen.add(99_998) and seen.add(100_001)


def _info(seq, source, gid=None):
    info = {'publication_sequence_number': seq, 'source_timestamp': source}
    if gid is not None:
        info['publisher_gid'] = {'data': gid}
    return info


def test_a_sample_through_two_readers_is_new_once_with_or_without_a_gid():
    """Kilted's MessageInfo names the writer; Jazzy's does not: both take each sample once."""
    for gid in (bytes(16), None):
        samples = Samples()
        assert samples.first_time(b'a', _info(1, 100, gid))
        assert not samples.first_time(b'a', _info(1, 100, gid))    # the second reader's copy
        assert samples.first_time(b'b', _info(2, 200, gid))


def test_without_a_gid_two_writers_with_the_same_numbers_are_both_kept():
    samples = Samples()
    assert samples.first_time(b'x', _info(1, 100))
    assert samples.first_time(b'x', _info(1, 101))      # another writer, a ns later
    assert samples.first_time(b'y', _info(1, 100))      # another writer, other bytes


def test_without_a_gid_the_memory_is_bounded():
    recent = RecentSamples()
    for i in range(RecentSamples.SIZE + 10):
        assert recent.add(i)
    assert not recent.add(RecentSamples.SIZE + 9)
    assert recent.add(0)                                # forgotten: beyond SIZE ago
    assert len(recent._keys) == RecentSamples.SIZE
