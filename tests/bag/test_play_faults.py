"""The player on bags that are not as they should be (issue 9 rows 9, 10, 11), the recorder on a
bad topic name (row 8), and the bag CLI's pass-through of the nodes' own options."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile  # noqa: E402

from _damage import chunk_messages, flip_inside_chunk  # noqa: E402
from _msgs import TOPICS, write_test_bag  # noqa: E402
from _waiting import wait_for  # noqa: E402
from hop_ros.bag.typesupport import import_message_type  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# A subscriber that never drops on its side: what is missing was lost by the player.
KEEP_ALL = QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1)


def _count(node, topic, type_name=None, raw=True):
    got = []
    node.create_subscription(import_message_type(type_name or TOPICS[topic][0]), topic,
                             got.append, KEEP_ALL, raw=raw)
    return got


def _play(spawn, child_env, bag, *args):
    # Every message counts here: the player waits until each one is acknowledged (beside a
    # busy core it exited 0 after its default 5 s when this subscriber had 815 of 1,014).
    return spawn([sys.executable, '-m', 'hop_ros.nodes.player', str(bag),
                  '--wait-for-all-acked', '0', *args],
                 name='player', env=child_env)


def _play_until_done(spawn, proc, executor, got, expected, timeout=90):
    wait_for(lambda: len(got) >= expected or proc.poll() is not None, timeout, spin=executor)
    # Whatever is still in flight arrives before the player exits (it waits for acks).
    wait_for(lambda: len(got) >= expected, 5, spin=executor)
    assert spawn.wait(proc, 30) == 0, spawn.output(proc)
    return spawn.output(proc)


def test_play_without_metadata_delivers_every_message_at_speed(spawn, child_env, ros_context,
                                                               tmp_path):
    """Row 10: metadata.yaml deleted, --rate 5: every state message arrives, 3 runs of 3."""
    bag = tmp_path / 'bag'
    written = write_test_bag(bag, n=6530)
    (bag / 'metadata.yaml').unlink()
    node = rclpy.create_node('row10', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    for run in range(3):
        got = _count(node, '/hopper/state')
        proc = _play(spawn, child_env, bag, '--rate', '5', '--topics', '/hopper/state',
                     '--wait-for-subscribers', str(run + 1))
        _play_until_done(spawn, proc, executor, got, len(written['/hopper/state']))
        assert len(got) == len(written['/hopper/state']), (run, len(got))
    executor.shutdown()
    node.destroy_node()


def test_play_skips_a_damaged_chunk_with_one_warning(spawn, child_env, ros_context, tmp_path):
    """Row 9: every message of the intact chunks is played, then exit 0."""
    bag = tmp_path / 'bag'
    write_test_bag(bag, n=1000, chunk_size=32 * 1024, max_chunk_interval=None)
    chunks = chunk_messages(bag / 'bag_0.mcap')
    assert len(chunks) == 5
    flip_inside_chunk(bag / 'bag_0.mcap', 2)
    intact = sum(len(c) for i, c in enumerate(chunks) if i != 2)
    node = rclpy.create_node('row9', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got = {t: _count(node, t) for t in TOPICS}
    proc = _play(spawn, child_env, bag, '--rate', '20', '--wait-for-subscribers', '4')
    total = lambda: sum(len(v) for v in got.values())  # noqa: E731
    wait_for(lambda: total() >= intact or proc.poll() is not None, 90, spin=executor)
    wait_for(lambda: total() >= intact, 5, spin=executor)
    assert spawn.wait(proc, 30) == 0, spawn.output(proc)
    out = spawn.output(proc)
    assert total() == intact
    warnings = [line for line in out.splitlines() if 'chunk 3 of 5' in line]
    assert len(warnings) == 1 and 'WARN' in warnings[0], out
    executor.shutdown()
    node.destroy_node()


def test_play_uses_the_files_schema_when_metadata_lies(spawn, child_env, ros_context, tmp_path):
    """Row 11: metadata.yaml says Imu, the file says Float64: a Float64 subscriber gets them all."""
    bag = tmp_path / 'bag'
    written = write_test_bag(bag, n=200)
    meta = bag / 'metadata.yaml'
    meta.write_text(meta.read_text().replace('type: std_msgs/msg/Float64',
                                             'type: sensor_msgs/msg/Imu'))
    node = rclpy.create_node('row11', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got = _count(node, '/hopper/apex')
    proc = _play(spawn, child_env, bag, '--topics', '/hopper/apex', '--wait-for-subscribers', '1')
    out = _play_until_done(spawn, proc, executor, got, len(written['/hopper/apex']))
    assert got == written['/hopper/apex']
    line = [x for x in out.splitlines() if 'sensor_msgs/msg/Imu' in x]
    assert len(line) == 1 and 'std_msgs/msg/Float64' in line[0], out
    executor.shutdown()
    node.destroy_node()


def test_recorder_bad_topic_name_is_one_line_and_creates_nothing(spawn, child_env, tmp_path):
    """Row 8."""
    out = tmp_path / 'X'
    proc = spawn([sys.executable, '-m', 'hop_ros.nodes.recorder', '-o', str(out), '--topics',
                  'bad//name'], name='recorder', env=child_env)
    assert spawn.wait(proc, 30) == 2
    text = spawn.output(proc)
    assert 'Traceback' not in text and 'bad//name' in text, text
    assert len([x for x in text.splitlines() if x.strip()]) == 1, text
    assert not out.exists()


def _hop_ros(env, *args, timeout=60):
    return subprocess.run([sys.executable, '-m', 'hop_ros.cli', *args], capture_output=True,
                          text=True, env=env, timeout=timeout)


def test_bag_cli_passes_leading_options_through(spawn, child_env, tmp_path):
    for verb, word in (('record', '--max-chunk-interval'), ('play', '--wait-for-subscribers')):
        res = _hop_ros(child_env, 'bag', verb, '--help')
        assert res.returncode == 0 and word in res.stdout, res
    write_test_bag(tmp_path / 'src', n=10)
    res = _hop_ros(child_env, 'bag', 'play', '--rate', '1000', str(tmp_path / 'src'))
    assert res.returncode == 0, res.stderr
    out = tmp_path / 'rec'
    proc = spawn([sys.executable, '-m', 'hop_ros.cli', 'bag', 'record', '-o', str(out),
                  '--topics', '/x'], name='bag_record', env=child_env)
    assert wait_for(lambda: (out / 'metadata.yaml').exists() or proc.poll() is not None, 30)
    assert proc.poll() is None, spawn.output(proc)
    proc.send_signal(2)
    assert spawn.wait(proc, 20) == 0, spawn.output(proc)
    bad = _hop_ros(child_env, 'bag', 'record', '-o', str(out))
    assert bad.returncode == 2 and 'already exists' in bad.stderr + bad.stdout
