"""The one recording path: how every node that records (the recorder, the analysis node's apex
log) turns received bytes into a bag, so a bag from either has the same layout.

Rules, defined here once:

- Topic names in a bag are absolute (``/hopper/apex``, ``/leg2/hopper/apex``), as rosbag2 and
  the live graph name them: :func:`absolute_topic`.
- A message's log time is the wall-clock (system) time it was received: the DDS reception time
  when the subscription provides MessageInfo (what rosbag2 uses), else the time the callback
  runs (:func:`receive_time_ns`). Never a node's ROS clock: with ``use_sim_time`` that is the
  simulation's, and bags of one run would not share one time line.
- Publish time is the header stamp for types with a std_msgs/Header, else the log time (the
  writer's rule, :meth:`hop_ros.bag.writer.BagWriter.write`).
- Offered QoS is stored in rosbag2's form (:func:`hop_ros.bag.metadata.qos_dict`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from typing import Any

from hop_ros.bag import metadata as md
from hop_ros.bag.writer import BagWriter
from hop_ros.interfaces import Qos


def absolute_topic(name: str, namespace: str = '/') -> str:
    """``name`` as the graph resolves it in ``namespace`` ('hopper/apex' -> '/hopper/apex').

    Remappings are rclpy's business: a node passes ``node.resolve_topic_name(name)`` when it
    may be remapped, which is absolute already and returned unchanged.
    """
    if name.startswith('/'):
        return name
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    return f'{ns}/{name}'


def receive_time_ns(message_info: Mapping[str, Any] | None = None) -> int:
    """The log time of a message received now (or with this rclpy MessageInfo)."""
    if message_info:
        stamp = message_info.get('received_timestamp')
        if stamp:
            return int(stamp)
    return time.time_ns()


def send_time_ns(message_info: Mapping[str, Any] | None) -> int | None:
    """The writer's send time (DDS source timestamp) of a received message, if DDS gave one:
    rosbag2's publish time. A sample repaired after a late match is received after newer ones;
    this keeps the order it was published in."""
    stamp = message_info.get('source_timestamp') if message_info else None
    return int(stamp) if stamp else None


class Recording:
    """A bag being recorded by a node: topics by their graph names, messages as received bytes.

        rec = Recording(path, namespace=node.get_namespace(), compression='zstd')
        rec.add_topic(APEX_TOPIC, TOPIC_TYPES[APEX_TOPIC], EVENT_QOS)
        rec.write(APEX_TOPIC, raw_bytes)               # in the raw subscription's callback
        rec.poll()                                     # from a timer: closes chunks by age
        rec.close()                                    # on shutdown
    """

    def __init__(self, path: str | os.PathLike, *, namespace: str = '/', **writer_options):
        self.namespace = namespace
        self.writer = BagWriter(path, **writer_options)

    @property
    def path(self):
        return self.writer.path

    @property
    def closed(self) -> bool:
        return self.writer.closed

    def topic(self, name: str) -> str:
        return absolute_topic(name, self.namespace)

    def add_topic(self, name: str, type_name: str, offered: Qos | list[dict]) -> str:
        """Declare a topic with the QoS its publishers offer; returns its name in the bag."""
        profiles = [md.qos_dict(offered)] if isinstance(offered, Qos) else list(offered)
        topic = self.topic(name)
        self.writer.add_topic(topic, type_name, profiles)
        return topic

    def write(self, name: str, data: bytes, message_info: Mapping[str, Any] | None = None,
              ) -> None:
        """Record one message received now (or as ``message_info`` says) on topic ``name``."""
        self.writer.write(self.topic(name), bytes(data), receive_time_ns(message_info))

    def poll(self) -> None:
        self.writer.poll()

    def close(self) -> None:
        self.writer.close()
