"""The player's replay order: log (received) time by default, publish (sent) time on request.

A recorder started beside a run can log a durable event after newer ones (it got the event by a
repair once it matched the writer late). The bag below is written that way: event 2 is logged
last, with its publish time in sequence.
"""

from __future__ import annotations

import importlib.util
import sys

import pytest

from _msgs import apex_event
from hop_ros.bag.reader import BagMessage, in_publish_order

T0 = 1_700_000_000_000_000_000
LOG_ORDER = [0, 1, 3, 4, 2]           # event i is published at T0 + i ms; 2 arrives last
needs_rclpy = pytest.mark.skipif(importlib.util.find_spec('rclpy') is None,
                                 reason='rclpy is not installed')


def _message(publish_ms: int, log_ms: int) -> BagMessage:
    return BagMessage('/t', 'std_msgs/msg/Empty', b'', T0 + log_ms * 1_000_000,
                      T0 + publish_ms * 1_000_000, None, None)


def test_publish_order_within_the_read_ahead_window():
    late = [_message(p, log) for log, p in enumerate(LOG_ORDER)]
    assert [m.publish_time_ns for m in in_publish_order(late)] == \
        sorted(m.publish_time_ns for m in late)
    # Beyond the window a late message is published as soon as it is read, as rosbag2's is.
    assert [(m.publish_time_ns - T0) // 1_000_000 for m in in_publish_order(late, 1)] == \
        [0, 1, 3, 2, 4]
    ties = [_message(0, log) for log in range(4)]
    assert list(in_publish_order(ties)) == ties          # equal publish times keep log order


def _write_late_bag(path) -> None:
    from rclpy.serialization import serialize_message

    from hop_ros.bag.metadata import qos_dict
    from hop_ros.bag.writer import BagWriter
    from hop_ros.interfaces import Qos

    with BagWriter(path) as writer:
        writer.add_topic('/hopper/apex_event', 'sensor_msgs/msg/JointState',
                         [qos_dict(Qos(depth=100, transient_local=True))])
        for log_ms, i in enumerate(LOG_ORDER):
            writer.write('/hopper/apex_event', serialize_message(apex_event(i)),
                         T0 + 10_000_000 * log_ms, T0 + 10_000_000 * i)


@needs_rclpy
@pytest.mark.parametrize('order, expected', [(None, LOG_ORDER),
                                             ('sent', sorted(LOG_ORDER))])
def test_player_replays_in_the_order_asked_for(spawn, child_env, ros_context, tmp_path, order,
                                               expected):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from sensor_msgs.msg import JointState

    from _waiting import wait_for

    bag = tmp_path / 'late'
    _write_late_bag(bag)
    node = rclpy.create_node('order_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    got: list[int] = []
    node.create_subscription(JointState, '/hopper/apex_event',
                             lambda m: got.append(m.header.stamp.sec),
                             QoSProfile(depth=100, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    args = ['--wait-for-subscribers', '1'] + (['--message-order', order] if order else [])
    proc = spawn([sys.executable, '-m', 'hop_ros.nodes.player', str(bag), *args],
                 name='player', env=child_env)
    try:
        assert wait_for(lambda: len(got) == len(expected) or proc.poll() not in (None, 0),
                        timeout=30, spin=executor), spawn.output(proc)
        assert got == expected           # apex_event(i) is stamped i s
        assert spawn.wait(proc, 20) == 0, spawn.output(proc)
    finally:
        executor.shutdown()
        node.destroy_node()


@needs_rclpy
def test_a_bad_message_order_is_one_line_and_exit_2(spawn, child_env, tmp_path):
    _write_late_bag(tmp_path / 'late')
    proc = spawn([sys.executable, '-m', 'hop_ros.nodes.player', str(tmp_path / 'late'),
                  '--ros-args', '-p', 'message_order:=random'], name='player', env=child_env)
    assert spawn.wait(proc, 30) == 2
    out = spawn.output(proc)
    assert 'Traceback' not in out and "message_order='random'" in out and 'sent' in out, out
