"""Schemas and hashes come from the installed interface files, expanded the rosbag2 way."""

import json
import sys
from pathlib import Path

import pytest

from hop_ros.bag import typesupport as ts
from hop_ros.bag.errors import BagError


def test_joint_state_definition_is_dependency_expanded():
    text = ts.message_definition('sensor_msgs/msg/JointState')
    parts = text.split('\n' + ts.SEPARATOR + '\n')
    assert parts[0] == (Path(sys.prefix) / 'share/sensor_msgs/msg/JointState.msg').read_text()
    assert [p.splitlines()[0] for p in parts[1:]] == ['MSG: std_msgs/Header',
                                                      'MSG: builtin_interfaces/Time']


def test_definition_decodes_with_mcap_ros2():
    from mcap_ros2._dynamic import generate_dynamic
    types = generate_dynamic('sensor_msgs/msg/JointState',
                             ts.message_definition('sensor_msgs/msg/JointState'))
    assert 'sensor_msgs/msg/JointState' in types


def test_type_hash_matches_json():
    data = json.loads((Path(sys.prefix) / 'share/std_msgs/msg/Float64.json').read_text())
    assert ts.type_hash('std_msgs/msg/Float64') == data['type_hashes'][0]['hash_string']
    assert ts.type_hash('std_msgs/Float64').startswith('RIHS01_')


def test_unknown_or_malformed_type_is_a_bag_error():
    with pytest.raises(BagError, match='no_such_msgs/msg/Thing'):
        ts.lookup('no_such_msgs/msg/Thing')
    with pytest.raises(BagError, match='expected "pkg/msg/Type"'):
        ts.lookup('JointState')


def test_header_stamp_peek_equals_deserialized_stamp():
    from rclpy.serialization import serialize_message
    from _msgs import apex_event
    msg = apex_event(7)
    stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
    assert ts.header_stamp_ns(serialize_message(msg)) == stamp
    assert ts.lookup('sensor_msgs/msg/JointState').has_header
    assert not ts.lookup('std_msgs/msg/Float64').has_header
