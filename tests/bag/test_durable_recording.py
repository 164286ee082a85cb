"""The recorder takes each topic with the QoS its writers offer, so durable events published
before it matched are still recorded, each exactly once (issue 7; rosbag2#967 and #1430)."""

from __future__ import annotations

import sys

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.qos import QoSProfile  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from _waiting import wait_for  # noqa: E402
from hop_ros.bag.reader import read_bag  # noqa: E402
from hop_ros.interfaces import APEX_TOPIC, EVENT_QOS  # noqa: E402
from hop_ros.nodes.common import profile  # noqa: E402

TOPIC = '/' + APEX_TOPIC
N = 500


def _recorder(spawn, child_env, out, *topics):
    return spawn([sys.executable, '-m', 'hop_ros.nodes.recorder', '-o', str(out),
                  '--topics', *(topics or (TOPIC,))], name='recorder', env=child_env)


def _stop(spawn, proc):
    proc.send_signal(2)
    assert spawn.wait(proc, 30) == 0, spawn.output(proc)


def _recorded(out, topic=TOPIC):
    return [m.decode().data for m in read_bag(out, topics=[topic])]


def _subscribed(spawn, proc, n=1):
    return lambda: spawn.output(proc).count('subscribed to') >= n or proc.poll() is not None


def test_events_published_before_the_recorder_started_are_all_recorded(
        spawn, child_env, ros_context, tmp_path):
    node = rclpy.create_node('early_writer', context=ros_context)
    pub = node.create_publisher(Float64, TOPIC, profile(EVENT_QOS))
    for i in range(N):
        pub.publish(Float64(data=float(i)))
    out = tmp_path / 'bag'
    rec = _recorder(spawn, child_env, out)
    assert wait_for(lambda: pub.get_subscription_count() >= 1 or rec.poll() is not None, 30)
    assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    _stop(spawn, rec)
    assert _recorded(out) == [float(i) for i in range(N)]
    node.destroy_node()


def test_recorder_started_beside_a_writer_that_publishes_at_once(spawn, child_env, ros_context,
                                                                 tmp_path):
    out = tmp_path / 'bag'
    rec = _recorder(spawn, child_env, out)             # no waiting: both start together
    node = rclpy.create_node('eager_writer', context=ros_context)
    pub = node.create_publisher(Float64, TOPIC, profile(EVENT_QOS))
    for i in range(N):
        pub.publish(Float64(data=float(i)))
    assert wait_for(lambda: pub.get_subscription_count() >= 1 or rec.poll() is not None, 30)
    assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    _stop(spawn, rec)
    assert _recorded(out) == [float(i) for i in range(N)]
    node.destroy_node()


def test_a_reader_alone_makes_no_subscription(spawn, child_env, ros_context, tmp_path):
    """rosbag2#967: a topic seen through a reader only must not get a default (volatile) one."""
    node = rclpy.create_node('reader_first', context=ros_context)
    node.create_subscription(Float64, TOPIC, lambda _m: None, profile(EVENT_QOS))
    out = tmp_path / 'bag'
    rec = _recorder(spawn, child_env, out)
    assert wait_for(lambda: 'recording into' in spawn.output(rec) or rec.poll() is not None, 30)
    # The recorder's graph shows the reader well before this; no subscription may follow it.
    assert not wait_for(_subscribed(spawn, rec), 2.0), spawn.output(rec)
    pub = node.create_publisher(Float64, TOPIC, profile(EVENT_QOS))
    for i in range(N):
        pub.publish(Float64(data=float(i)))
    assert wait_for(lambda: pub.get_subscription_count() >= 2 or rec.poll() is not None, 30)
    assert pub.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    _stop(spawn, rec)
    assert _recorded(out) == [float(i) for i in range(N)]
    node.destroy_node()


def test_a_durable_writer_after_a_volatile_one_is_recorded_once(spawn, child_env, ros_context,
                                                                tmp_path):
    """A volatile writer first (so a volatile subscription), then a durable one that published
    before the recorder saw it: its history is recorded, and nothing twice."""
    out = tmp_path / 'bag'
    rec = _recorder(spawn, child_env, out)
    node = rclpy.create_node('mixed_writers', context=ros_context)
    volatile = node.create_publisher(Float64, TOPIC, QoSProfile(depth=100))
    assert wait_for(lambda: volatile.get_subscription_count() >= 1 or rec.poll() is not None, 30)
    for i in range(10):
        volatile.publish(Float64(data=-1.0 - i))
    assert volatile.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    other = rclpy.create_node('durable_writer', context=ros_context)
    durable = other.create_publisher(Float64, TOPIC, profile(EVENT_QOS))
    for i in range(N):                                  # at once, before any match
        durable.publish(Float64(data=float(i)))
    # The recorder's volatile subscription matches the new writer too; its durable one (made
    # once it sees the writer's offer) receives the history: both deliver the live part.
    assert wait_for(lambda: durable.get_subscription_count() >= 2 or rec.poll() is not None, 30), \
        spawn.output(rec)
    for i in range(N, N + 100):
        durable.publish(Float64(data=float(i)))
    assert durable.wait_for_all_acked(rclpy.duration.Duration(seconds=20))
    _stop(spawn, rec)
    got = _recorded(out)
    assert sorted(x for x in got if x < 0) == sorted(-1.0 - i for i in range(10))
    # Each exactly once (history arrives after the live part, so log times are not in order).
    assert sorted(x for x in got if x >= 0) == [float(i) for i in range(N + 100)]
    node.destroy_node()
    other.destroy_node()
