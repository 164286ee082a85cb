"""Suite-like test messages, built the way the suite's nodes build them."""

from __future__ import annotations


def state(i: int):
    from sensor_msgs.msg import JointState
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(i * 1_000_000, 1_000_000_000)
    m.name = ['y', 'ydot']
    m.position = [1.0 + i * 1e-3, -0.5]
    m.velocity = [0.25 * i, 0.0]
    return m


def apex_event(i: int):
    from sensor_msgs.msg import JointState
    m = JointState()
    m.header.stamp.sec, m.header.stamp.nanosec = i, 123_456_789
    m.name = ['apex' if i % 2 == 0 else 'release']
    m.position = [1.1 + i * 1e-4]
    return m


def apex(i: int):
    from std_msgs.msg import Float64
    return Float64(data=1.1 + i * 1e-4)


def clock(i: int):
    from rosgraph_msgs.msg import Clock
    m = Clock()
    m.clock.sec, m.clock.nanosec = divmod(i * 1_000_000, 1_000_000_000)
    return m


TOPICS = {  # topic: (type name, factory)
    '/hopper/state': ('sensor_msgs/msg/JointState', state),
    '/hopper/apex_event': ('sensor_msgs/msg/JointState', apex_event),
    '/hopper/apex': ('std_msgs/msg/Float64', apex),
    '/clock': ('rosgraph_msgs/msg/Clock', clock),
}


def write_test_bag(path, n: int = 200, period_ns: int = 1_000_000, **writer_kwargs):
    """A bag of the four suite topics: message i at log time t0 + i*period. Returns the bytes."""
    from rclpy.serialization import serialize_message

    from hop_ros.bag.metadata import qos_dict
    from hop_ros.bag.writer import BagWriter
    from hop_ros.interfaces import Qos

    t0 = 1_700_000_000_000_000_000
    written = {t: [] for t in TOPICS}
    with BagWriter(path, **writer_kwargs) as writer:
        for topic, (type_name, _) in TOPICS.items():
            latched = topic == '/hopper/apex_event'
            writer.add_topic(topic, type_name, [qos_dict(Qos(depth=100,
                                                             transient_local=latched))])
        for i in range(n):
            for topic, (_, make) in TOPICS.items():
                if topic != '/hopper/state' and i % 10:
                    continue
                data = serialize_message(make(i))
                writer.write(topic, data, t0 + i * period_ns)
                written[topic].append(data)
    return written
