"""The two forms a muscle-force command travels in, shared by the actuator and the simulator.

``joint_state`` (ours): sensor_msgs/JointState on ``muscle/force``, stamped with the state it
answers, name ['muscle'], effort [F], position [activation used] -- the simulator can pair each
answer with its step exactly. ``float64_multi_array`` (ros2_control's shape): one value per
joint, the force, on ``<controller>/commands`` as forward_command_controller with
``interface_name: effort`` takes it; it carries no stamp, so an answer belongs to the step being
waited for. See msg_docs/muscle_force.md.
"""

from __future__ import annotations

import math

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from hop_ros.interfaces import (COMMAND_FORMS, CONTROLLER_COMMAND_TOPIC, FORCE_TOPIC,
                                MUSCLE_JOINT)

JOINT_STATE, MULTI_ARRAY = COMMAND_FORMS


def command_type(form: str):
    return JointState if form == JOINT_STATE else Float64MultiArray


def command_topic(form: str, topic: str) -> str:
    """The topic a command goes to: ``topic``, or the form's default when empty."""
    if topic:
        return topic
    return FORCE_TOPIC if form == JOINT_STATE else CONTROLLER_COMMAND_TOPIC


def new_command(form: str):
    """A reusable command message (publish serialises at once, so one object serves)."""
    if form == JOINT_STATE:
        return JointState(name=[MUSCLE_JOINT], position=[0.0], effort=[0.0])
    return Float64MultiArray(data=[0.0])


def fill_command(msg, form: str, force: float, activation: float, stamp, frame_id: str) -> None:
    if form == JOINT_STATE:
        msg.header.stamp = stamp
        msg.header.frame_id = frame_id
        msg.position[0] = activation
        msg.effort[0] = force
    else:
        msg.data[0] = force


def read_command(msg, form: str) -> tuple[tuple[int, int] | None, float | None]:
    """(stamp as (sec, nanosec) or None, force or None if the message holds no finite force)."""
    if form == JOINT_STATE:
        values = msg.effort
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec)
    else:
        values = msg.data
        stamp = None
    if len(values) < 1 or not math.isfinite(values[0]):
        return stamp, None
    return stamp, float(values[0])
