"""Recorder and player over real DDS: round trip, SIGKILL + recover, replay."""

from __future__ import annotations

import signal
import sys
import time

import numpy as np
import pytest
import yaml

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import DurabilityPolicy, QoSProfile  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from _msgs import TOPICS, write_test_bag  # noqa: E402
from _waiting import wait_for  # noqa: E402
from hop_ros import rosenv  # noqa: E402
from hop_ros.bag.reader import read_bag  # noqa: E402
from hop_ros.bag.recover import recover_bag  # noqa: E402
from hop_ros.bag.typesupport import import_message_type  # noqa: E402

LATCHED = QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL)
N_ROUND_TRIP = 3000   # states in the live round trip (and a tenth of that of the other topics)


def _decoded(topic_to_bytes):
    """Bytes -> rclpy messages (CDR padding bytes are not part of a message's value)."""
    from rclpy.serialization import deserialize_message
    return {t: [deserialize_message(b, import_message_type(TOPICS[t][0])) for b in v]
            for t, v in topic_to_bytes.items()}


def _differences(got, sent) -> str:
    """Where the recorded messages differ from the sent ones, topic by topic (what an assertion
    on the whole dict cannot show: a stress round's failure showed neither counts nor where)."""
    lines = []
    for topic, want in _decoded(sent).items():
        have = _decoded({topic: got[topic]})[topic]
        if have != want:
            first = next((i for i, (a, b) in enumerate(zip(have, want)) if a != b),
                         min(len(have), len(want)))
            lines.append(f'{topic}: {len(have)} recorded of {len(want)} sent, the first '
                         f'difference at #{first}: recorded {have[first:first + 1]}, sent '
                         f'{want[first:first + 1]}')
    return '\n'.join(lines)


def _publishers(node, keep: int | None = None):
    """A publisher per topic; with ``keep``, each keeps its last ``keep`` samples for a reader
    to repair (else 1,000, and the latched topic 100)."""
    pubs = {}
    for topic, (type_name, _) in TOPICS.items():
        qos = QoSProfile(depth=keep or LATCHED.depth, durability=LATCHED.durability) \
            if topic == '/hopper/apex_event' else QoSProfile(depth=keep or 1000)
        pubs[topic] = node.create_publisher(import_message_type(type_name), topic, qos)
    return pubs


def _start_recorder(spawn, child_env, out, *extra):
    return spawn([sys.executable, '-m', 'hop_ros.nodes.recorder', '-o', str(out),
                  '--topics', *TOPICS, *extra], name='recorder', env=child_env)


def _wait_matched(pubs, proc, spawn):
    ok = wait_for(lambda: all(p.get_subscription_count() >= 1 for p in pubs.values())
                  or proc.poll() is not None, timeout=20)
    assert ok and proc.poll() is None, spawn.output(proc)


@pytest.mark.parametrize('sig,compression', [(signal.SIGINT, 'zstd'), (signal.SIGTERM, 'lz4')])
def test_record_live_round_trip(spawn, child_env, ros_context, tmp_path, sig, compression):
    out = tmp_path / 'bag'
    proc = _start_recorder(spawn, child_env, out, '--compression', compression,
                           '--split-size', str(64 * 1024), '--chunk-size', '8192')
    node = rclpy.create_node('test_pub', context=ros_context)
    # Every sample stays in its writer until the end: what the bag lacks, the recorder lost.
    # (With the last 1,000 kept, a stress round's bag lacked some: a recorder starved of CPU
    # during the burst could not have them repaired.)
    pubs = _publishers(node, keep=N_ROUND_TRIP)
    _wait_matched(pubs, proc, spawn)
    sent = {t: [] for t in TOPICS}
    before_ns = time.time_ns()
    for i in range(N_ROUND_TRIP):
        for topic, (_, make) in TOPICS.items():
            if topic != '/hopper/state' and i % 10:
                continue
            msg = make(i)
            pubs[topic].publish(msg)
            sent[topic].append(serialize_message(msg))
        if i % 200 == 0:
            time.sleep(0.01)  # a publisher that pauses now and then, like a real one
    for pub in pubs.values():
        assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=10))
    after_ns = time.time_ns()
    proc.send_signal(sig)
    assert spawn.wait(proc, 20) == 0, spawn.output(proc)
    got = {t: [] for t in TOPICS}
    decoded_positions = []
    # In publish order: a durable topic's first samples can come by repair (the recorder's
    # reader matched this writer after the writer matched it), so they are logged after newer
    # ones (a stress round: /hopper/apex).
    for m in sorted(read_bag(out), key=lambda m: m.publish_time_ns):
        got[m.topic].append(m.data)
        if m.topic == '/hopper/state' and len(decoded_positions) < 5:
            decoded_positions.append(list(m.decode().position))
    publish, log = (np.array([getattr(m, f) for m in read_bag(out)])
                    for f in ('publish_time_ns', 'log_time_ns'))
    # As rosbag2 records them: publish time is the writer's send time (this test's publish
    # calls), log time the reception; a message is received after it was sent.
    assert before_ns <= publish.min() and publish.max() <= after_ns
    assert np.all(publish <= log)
    assert _decoded(got) == _decoded(sent), _differences(got, sent)   # every message, equal
    assert decoded_positions[0] == list(TOPICS['/hopper/state'][1](0).position)
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert len(meta['files']) > 1                        # the size split happened
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in meta['topics_with_message_count']}
    assert counts == {t: len(v) for t, v in sent.items()}
    qos = {e['topic_metadata']['name']: e['topic_metadata']['offered_qos_profiles'][0]
           for e in meta['topics_with_message_count']}
    assert qos['/hopper/apex_event']['durability'] == 'transient_local'
    assert qos['/hopper/state']['reliability'] == 'reliable'
    node.destroy_node()


def test_sigkill_then_recover_loses_at_most_the_open_chunk(spawn, child_env, ros_context,
                                                          tmp_path):
    interval = 0.5
    rate = 400.0  # messages/s on hopper/state
    out = tmp_path / 'bag'
    proc = _start_recorder(spawn, child_env, out, '--max-chunk-interval', str(interval))
    node = rclpy.create_node('test_pub', context=ros_context)
    pubs = _publishers(node)
    _wait_matched(pubs, proc, spawn)
    sent = []
    t0 = time.monotonic()
    i = 0
    while time.monotonic() - t0 < 3.0:
        msg = TOPICS['/hopper/state'][1](i)
        pubs['/hopper/state'].publish(msg)
        sent.append(serialize_message(msg))
        i += 1
        time.sleep(max(0.0, t0 + i / rate - time.monotonic()))
    pubs['/hopper/state'].wait_for_all_acked(rclpy.duration.Duration(seconds=5))
    spawn.kill(proc)                                     # SIGKILL: no chance to close
    with pytest.raises(Exception, match='truncated'):
        list(read_bag(out))
    report = recover_bag(out)
    got = [m.data for m in read_bag(out, topics=['/hopper/state'])]
    assert _decoded({'/hopper/state': got}) == \
        _decoded({'/hopper/state': sent[:len(got)]})     # an exact prefix
    lost = len(sent) - len(got)
    # The open chunk is at most `interval` old (+ one poll tick); allow 1 s more for delivery.
    assert lost <= rate * (interval + 1.0), (lost, report.lines())
    assert len(got) > 0
    node.destroy_node()


def _collector(node, topics, raw=True):
    got = {t: [] for t in topics}
    for topic in topics:
        type_name = TOPICS[topic][0]
        qos = LATCHED if topic == '/hopper/apex_event' else QoSProfile(depth=1000)
        node.create_subscription(import_message_type(type_name), topic,
                                 lambda data, t=topic: got[t].append(data), qos, raw=raw)
    return got


def _player(spawn, child_env, bag, *args):
    # Every message counts: the player waits until each one is acknowledged.
    return spawn([sys.executable, '-m', 'hop_ros.nodes.player', str(bag),
                  '--wait-for-all-acked', '0', *args],
                 name='player', env=child_env)


def test_player_replays_every_message_with_recorded_qos(spawn, child_env, ros_context, tmp_path):
    written = write_test_bag(tmp_path / 'bag', n=400)
    node = rclpy.create_node('test_sub', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got = _collector(node, list(TOPICS))
    proc = _player(spawn, child_env, tmp_path / 'bag', '--wait-for-subscribers', '4')
    assert wait_for(lambda: all(len(got[t]) == len(written[t]) for t in TOPICS)
                    or proc.poll() not in (None, 0), timeout=30, spin=executor), \
        spawn.output(proc)
    assert _decoded(got) == _decoded(written)
    info = node.get_publishers_info_by_topic('/hopper/apex_event')
    assert info and info[0].qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert spawn.wait(proc, 20) == 0
    executor.shutdown()
    node.destroy_node()


def test_player_topics_offset_loop_and_clock(spawn, child_env, ros_context, tmp_path):
    written = write_test_bag(tmp_path / 'bag', n=200)  # 0.2 s of bag, 1 ms apart
    node = rclpy.create_node('test_sub', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got = _collector(node, ['/hopper/state', '/hopper/apex'])
    clock = []
    from rosgraph_msgs.msg import Clock
    node.create_subscription(Clock, '/clock', lambda m: clock.append(
        m.clock.sec * 10**9 + m.clock.nanosec), 100)
    proc = _player(spawn, child_env, tmp_path / 'bag', '--topics', '/hopper/state',
                   '--start-offset', '0.1', '--loop', '--clock', '200',
                   '--wait-for-subscribers', '1')
    expected = written['/hopper/state'][100:]
    assert wait_for(lambda: len(got['/hopper/state']) >= 2 * len(expected)
                    or proc.poll() is not None, timeout=30, spin=executor), spawn.output(proc)
    rosenv.stop(proc)
    state = got['/hopper/state']
    assert _decoded({'/hopper/state': state[:2 * len(expected)]}) == \
        _decoded({'/hopper/state': expected + expected})      # offset respected, looped
    assert got['/hopper/apex'] == []                           # --topics respected
    t0 = 1_700_000_000_000_000_000
    assert clock and all(t0 + 100 * 10**6 <= c <= t0 + 200 * 10**6 for c in clock)
    first_pass = clock[:clock.index(max(clock)) + 1]
    assert first_pass == sorted(first_pass)                    # bag time runs forward
    executor.shutdown()
    node.destroy_node()


def test_bad_player_and_recorder_parameters_are_one_line_errors(spawn, child_env, tmp_path):
    write_test_bag(tmp_path / 'bag', n=10)
    for cmd, word in (
            (['hop_ros.nodes.player', str(tmp_path / 'bag'), '--rate', '0'], 'rate'),
            (['hop_ros.nodes.player', str(tmp_path / 'bag'), '--topics', '/nope'], '/nope'),
            (['hop_ros.nodes.recorder', '-o', str(tmp_path / 'bag')], 'already exists'),
            (['hop_ros.nodes.recorder', '-o', str(tmp_path / 'x'), '--ros-args', '-p',
              'compression:=gzip'], 'gzip')):
        proc = spawn([sys.executable, '-m', *cmd], name=cmd[0], env=child_env)
        assert spawn.wait(proc, 30) == 2
        text = spawn.output(proc)
        assert 'Traceback' not in text and word in text, text
