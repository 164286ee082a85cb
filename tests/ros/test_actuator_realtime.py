"""The actuator as the suite runs it in realtime (``activation_timeout`` 0): it waits for the
first stamped value of its pattern node, then never again."""

from __future__ import annotations

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from hop_ros.interfaces import (ACTIVATION_JOINT, ACTIVATION_STAMPED_QOS,  # noqa: E402
                                ACTIVATION_STAMPED_TOPIC, COMMAND_QOS, FORCE_TOPIC, HOPPER_JOINT,
                                STATE_QOS, STATE_TOPIC)
from hop_ros.nodes.actuator import ActuatorNode  # noqa: E402
from hop_ros.nodes.common import profile, stamp_ns, time_msg  # noqa: E402


def _state(ns: int) -> JointState:
    msg = JointState(name=[HOPPER_JOINT], position=[1.1], velocity=[0.0], effort=[0.0])
    msg.header.stamp = time_msg(ns)
    return msg


def _value(ns: int, a: float) -> JointState:
    msg = JointState(name=[ACTIVATION_JOINT], position=[a])
    msg.header.stamp = time_msg(ns)
    return msg


def test_realtime_actuator_waits_for_the_first_stamped_value_only(tools, ros_context):
    """A run must not start on activations the pattern node has not computed yet (a realtime
    run beside a busy core fell through the ground: its pattern node started 0.5 s after the
    actuator); after the first value, a state without its own is answered at once."""
    act = ActuatorNode(context=ros_context, parameter_overrides=[
        Parameter('activation_source', value='auto'),
        Parameter('activation_timeout', value=0.0)])
    io = rclpy.create_node('io', context=ros_context)
    state_pub = io.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
    value_pub = io.create_publisher(JointState, ACTIVATION_STAMPED_TOPIC,
                                    profile(ACTIVATION_STAMPED_QOS))
    answers: list[tuple[int, float]] = []
    force_sub = io.create_subscription(
        JointState, FORCE_TOPIC, lambda m: answers.append((stamp_ns(m.header.stamp),
                                                           m.position[0])),
        profile(COMMAND_QOS))
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (act, io):
        executor.add_node(node)
    spin_until = tools.spin_until
    try:
        assert spin_until(executor, lambda: act.count_publishers(ACTIVATION_STAMPED_TOPIC) >= 1
                          and act.count_publishers(STATE_TOPIC) >= 1
                          and force_sub.get_publisher_count() >= 1)
        state_pub.publish(_state(0))
        # Taken, and held for its value (the actuator's one pending state).
        assert spin_until(executor, lambda: act._pending is not None)
        assert answers == []
        value_pub.publish(_value(0, 0.7))
        assert spin_until(executor, lambda: len(answers) == 1)
        assert answers == [(0, 0.7)] and act.fallbacks == 0
        state_pub.publish(_state(1_000_000))
        assert spin_until(executor, lambda: len(answers) == 2)
        assert answers[1] == (1_000_000, 0.7) and act.fallbacks == 1
        # Where it starved: the longest run of such answers, its first state, the newest value.
        state_pub.publish(_state(2_000_000))
        assert spin_until(executor, lambda: len(answers) == 3)
        value_pub.publish(_value(3_000_000, 0.4))
        assert spin_until(executor, lambda: 3_000_000 in act._stamped)
        for ns in (3_000_000, 4_000_000):
            state_pub.publish(_state(ns))
            assert spin_until(executor, lambda: answers[-1][0] == ns)
        assert answers[2:] == [(2_000_000, 0.7), (3_000_000, 0.4), (4_000_000, 0.4)]
        assert act.fallbacks == 3 and act.longest_run == (2, 1_000_000, 0)
    finally:
        for node in (act, io):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
