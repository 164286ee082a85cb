"""recorder: record topics of the live graph into a rosbag2 MCAP bag.

Like rosbag2, the recorder takes each topic with the QoS its writers offer, and more strictly:

- A topic is subscribed only once a *writer* is on the graph, with that writer's offered
  durability and reliability (a topic seen through its readers alone says nothing about what
  is offered: rosbag2#967). So a TRANSIENT_LOCAL writer's history, everything it published
  before the recorder matched it, is recorded.
- Every writer gets a reader that matches its offer exactly: a durable writer that appears
  after a volatile one (so after a volatile subscription was made) gets a durable
  subscription of its own. Writers can then reach the recorder through two readers; each
  message is recorded once (:mod:`hop_ros.bag.duplicates`).

Readers are held by a hidden helper node that no executor spins: a timer of this node drains
them (``take_message``, which gives MessageInfo; the EventsExecutor this node runs on cannot).
The CDR bytes are written as received, never deserialized, through
:class:`hop_ros.bag.recording.Recording` (absolute topic names; as rosbag2 records them, the DDS
reception time as log time and the writer's send time as publish time).

SIGINT/SIGTERM only set a flag (our own handlers, not rclpy's): a signal never interrupts a
write half-way, and the bag is finished (last chunk, index, metadata.yaml) before exit.

    recorder [-o DIR] [--topics T ...] [--compression zstd|lz4|none] [--max-chunk-interval S]
             [--chunk-size BYTES] [--split-size BYTES] [--split-duration S]
             [--qos-history keep_all|keep_last] [--qos-depth N] [--ros-args ...]
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from hop_ros.bag import metadata as md
from hop_ros.bag.duplicates import Samples
from hop_ros.bag.errors import BagError
from hop_ros.bag.recording import Recording, absolute_topic, receive_time_ns, send_time_ns
from hop_ros.bag.typesupport import import_message_type
from hop_ros.bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE
from hop_ros.interfaces import RECORDER, SUITE_TOPICS
from hop_ros.nodes.common import check_parameter_overrides, declare_string, descriptor

QOS_HISTORIES = ('keep_all', 'keep_last')
_GLOB = '*?['
# A drain pass takes at most this many messages from one reader, so the timers stay on time.
_DRAIN_BATCH = 5000


def _check_topic(pattern: str, namespace: str) -> str:
    """The absolute form of a topic name or glob; BagError naming it if it is not valid."""
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_full_topic_name import validate_full_topic_name
    topic = absolute_topic(pattern, namespace)
    probe = ''.join('x' if c in _GLOB + ']' else c for c in topic)
    try:
        validate_full_topic_name(probe)
    except InvalidTopicNameException as exc:
        reason = str(exc).splitlines()[0].removeprefix('Invalid topic name: ')
        raise BagError(f'topic {pattern!r}: not a valid ROS topic name ({reason})') from None
    return topic


@dataclass
class _Topic:
    name: str
    type_name: str
    msg_type: object = None
    readers: dict = field(default_factory=dict)    # (durable, reliable) -> Subscription
    samples: Samples = field(default_factory=Samples)   # what was recorded, for duplicates
    ignored: bool = False


class Recorder(Node):
    """Subscribes (raw) to the chosen topics and writes every message into one bag."""

    def __init__(self, **kwargs):
        super().__init__(RECORDER, **kwargs)
        self._declare()
        # Before the bag exists: a misspelt parameter must not leave an empty bag behind.
        check_parameter_overrides(self)
        p = self._params()
        # Checked before anything is created: a bad name leaves no bag directory behind.
        self._patterns = [_check_topic(t, self.get_namespace())
                          for t in (p['topics'] or SUITE_TOPICS)]
        self._depth = p['qos_depth']
        self._keep_all = p['qos_history'] == 'keep_all'
        self.drain_time = p['stop_drain']
        # Completed when recording cannot go on (run_node then ends the spin); exit_status is
        # what the process returns.
        self.done = Future()
        self.exit_status = 0
        output = p['output'] or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
        self.recording = Recording(
            output, compression=p['compression'], chunk_size=p['chunk_size'],
            max_chunk_interval=p['max_chunk_interval'],
            split_size=p['split_size'] or None, split_duration=p['split_duration'] or None)
        self.writer = self.recording.writer
        # Holds the readers; never added to an executor (see the module docstring). Hidden
        # (leading underscore) and unique, so a second recorder in the namespace is fine.
        self._readers_node = Node(f'_{self.get_name()}_readers_{os.getpid()}',
                                  namespace=self.get_namespace(), context=self.context,
                                  start_parameter_services=False,
                                  enable_rosout=False)
        self._topics: dict[str, _Topic] = {}
        self.get_logger().info(f'recording into {self.writer.path} '
                               f'(topics: {", ".join(self._patterns)})')
        self._discover()
        self.create_timer(p['discovery_period'], self._discover)
        self.create_timer(p['poll_period'], self._drain)
        # Chunks of an idle topic still close on time.
        self.create_timer(min(0.1, p['max_chunk_interval'] / 4), self._tick)

    # -- parameters ----------------------------------------------------------------------------

    def _declare(self) -> None:
        desc = descriptor

        self.declare_parameter('topics', [''], desc(
            'topics to record (globs allowed); empty = all suite topics',
            ptype=ParameterType.PARAMETER_STRING_ARRAY))
        self.declare_parameter('output', '', desc('bag directory to create (default: '
                                                  'rosbag2_<date>-<time>)'))
        declare_string(self, 'compression', 'zstd', 'chunk compression',
                       choices=tuple(COMPRESSIONS))
        self.declare_parameter('chunk_size', DEFAULT_CHUNK_SIZE, desc(
            'close a chunk at this many bytes', ints=(1024, 1 << 30)))
        self.declare_parameter('max_chunk_interval', 1.0, desc(
            'close a chunk at this age [s]: the most a SIGKILL can lose', floats=(0.01, 60.0)))
        self.declare_parameter('split_size', 0, desc(
            'start a new file at this many bytes (0 = never)', ints=(0, 1 << 50)))
        self.declare_parameter('split_duration', 0.0, desc(
            'start a new file after this many seconds (0 = never)', floats=(0.0, 1e9)))
        self.declare_parameter('discovery_period', 0.25, desc(
            'look for new topics and writers this often [s]', floats=(0.01, 60.0)))
        self.declare_parameter('poll_period', 0.005, desc(
            'take what the readers hold this often [s]', floats=(0.0005, 1.0)))
        self.declare_parameter('stop_drain', 0.3, desc(
            'on SIGINT/SIGTERM, keep writing what already arrived for this long [s]',
            floats=(0.0, 10.0)))
        # ~1 s of headroom at 10k msgs/s: a Python subscriber stalls now and then (GC, chunk
        # compression, other processes), and DDS keeps what arrives meanwhile in this history.
        self.declare_parameter('qos_depth', 10000, desc(
            'subscription history depth: headroom for bursts (keep_last)', ints=(1, 1_000_000)))
        # keep_all on a reliable topic: when the recorder falls behind, DDS holds the publisher
        # back instead of overwriting what was not yet written (zero loss, at the price of
        # slowing a publisher that outruns the recorder). keep_last: rosbag2's behaviour.
        declare_string(self, 'qos_history', 'keep_all',
                       'keep_all (reliable topics never lose a message) | keep_last (qos_depth)',
                       choices=QOS_HISTORIES)

    def _params(self) -> dict:
        names = ('topics', 'output', 'compression', 'chunk_size', 'max_chunk_interval',
                 'split_size', 'split_duration', 'discovery_period', 'poll_period', 'qos_depth',
                 'stop_drain', 'qos_history')
        p = {n: self.get_parameter(n).value for n in names}
        p['topics'] = [t for t in (p['topics'] or []) if t]
        if p['split_size'] and p['split_size'] < p['chunk_size']:
            raise BagError(f'parameter split_size={p["split_size"]}: expected 0 or >= '
                           f'chunk_size ({p["chunk_size"]})')
        return p

    # -- graph ---------------------------------------------------------------------------------

    def _wanted(self, topic: str) -> bool:
        return any(fnmatch.fnmatchcase(topic, pat) for pat in self._patterns)

    def _discover(self) -> None:
        for name, types in self.get_topic_names_and_types():
            if not self._wanted(name):
                continue
            topic = self._topics.get(name)
            if topic is None:
                if len(types) != 1:
                    self.get_logger().warning(f'{name}: {len(types)} types on the graph '
                                              f'({", ".join(types)}); not recorded')
                    self._topics[name] = _Topic(name, '', ignored=True)
                    continue
                topic = _Topic(name, types[0])
            if topic.ignored:
                continue
            # Writers only: a topic known through its readers alone has no offer to follow.
            writers = [w.qos_profile for w in self.get_publishers_info_by_topic(name)]
            if writers:
                self._topics[name] = topic
                self._follow(topic, writers)

    def _follow(self, topic: _Topic, offers: list[QoSProfile]) -> None:
        """Give every offer (durability, reliability) a reader that matches it exactly."""
        if topic.msg_type is None:
            try:
                topic.msg_type = import_message_type(topic.type_name)
                self.writer.add_topic(topic.name, topic.type_name,
                                      [md.offered_qos_dict(q) for q in offers])
            except BagError as exc:
                self.get_logger().error(f'{topic.name}: cannot record type {topic.type_name} '
                                        f'({exc})')
                topic.ignored = True
                return
        for key in sorted({(q.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                            q.reliability == ReliabilityPolicy.RELIABLE) for q in offers}):
            if key in topic.readers:
                continue
            durable, reliable = key
            qos = QoSProfile(
                history=HistoryPolicy.KEEP_ALL if self._keep_all and reliable
                else HistoryPolicy.KEEP_LAST, depth=self._depth,
                reliability=ReliabilityPolicy.RELIABLE if reliable
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if durable
                else DurabilityPolicy.VOLATILE)
            topic.readers[key] = self._readers_node.create_subscription(
                topic.msg_type, topic.name, _never_called, qos, raw=True)
            self.get_logger().info(
                f'subscribed to {topic.name} [{topic.type_name}] '
                f'({"transient_local" if durable else "volatile"}, '
                f'{"reliable" if reliable else "best_effort"})')

    # -- messages ------------------------------------------------------------------------------

    def _drain(self) -> None:
        """Write what every reader holds; a writer's sample that came twice is written once."""
        if self.done.done():
            return
        write = self.writer.write
        try:
            for topic in self._topics.values():
                name, first_time = topic.name, topic.samples.first_time
                for reader in topic.readers.values():
                    take, msg_type = reader.handle.take_message, reader.msg_type
                    with reader.handle:
                        for _ in range(_DRAIN_BATCH):
                            taken = take(msg_type, True)
                            if taken is None:
                                break
                            data, info = taken
                            if not first_time(data, info):
                                continue
                            write(name, data, receive_time_ns(info), send_time_ns(info))
        except OSError as exc:
            self._write_failed(exc)

    # -- lifecycle -----------------------------------------------------------------------------

    def _tick(self) -> None:
        if self.done.done():
            return
        try:
            self.writer.poll()
        except OSError as exc:
            self._write_failed(exc)

    def _write_failed(self, exc: OSError) -> None:
        """Disk full, file gone, ...: stop recording, keep what is written, exit non-zero."""
        if self.done.done():
            return
        self.get_logger().error(f'cannot write {self.writer.path}: {exc.strerror or exc}; '
                                f'stopping (the bag keeps what was written before)')
        self.exit_status = 1
        self.done.set_result('write failed')

    def finish_run(self, executor) -> None:
        """After the stop signal: messages DDS already delivered are still written.

        run_nodes ignores a second SIGINT/SIGTERM meanwhile: the default handlers would raise
        inside a write (a half-written chunk) or, for SIGTERM, end the process with the bag
        unfinished.
        """
        executor.spin_until_future_complete(Future(), timeout_sec=self.drain_time)

    def destroy_node(self) -> None:
        # A bag is only complete (summary, metadata.yaml) once closed. A recorder refused while
        # it started (a bad parameter) has neither bag nor readers.
        if hasattr(self, 'recording'):
            self._drain()
            self.close_bag()
            self._readers_node.destroy_node()
        super().destroy_node()

    def close_bag(self) -> None:
        if not self.writer.closed:
            try:
                self.writer.close()
            except OSError as exc:
                self.get_logger().error(
                    f'cannot finish {self.writer.path}: {exc.strerror or exc}; what was written '
                    f'up to the last complete chunk is readable (hop-ros bag recover)')
                self.exit_status = 1
                return
            counts = ', '.join(f'{t}: {n}' for t, n in self.writer.counts().items())
            self.get_logger().info(f'closed {self.writer.path}: {self.writer.message_count} '
                                   f'messages ({counts or "no topics"})')


def _never_called(_data) -> None:
    """The readers' callback: their node is never spun, the recorder takes from them."""


def _parse_cli(argv: Sequence[str]) -> list:
    """Friendly flags -> ROS parameter overrides (``--ros-args -p`` works as well)."""
    from rclpy.parameter import Parameter
    parser = argparse.ArgumentParser(prog='recorder', description=__doc__.split('\n\n')[0])
    parser.add_argument('-o', '--output')
    parser.add_argument('--topics', nargs='+')
    parser.add_argument('--compression', choices=sorted(COMPRESSIONS))
    parser.add_argument('--chunk-size', type=int)
    parser.add_argument('--max-chunk-interval', type=float)
    parser.add_argument('--split-size', type=int)
    parser.add_argument('--split-duration', type=float)
    parser.add_argument('--qos-depth', type=int)
    parser.add_argument('--qos-history', choices=QOS_HISTORIES)
    args = parser.parse_args(argv)
    overrides = []
    for name, value in vars(args).items():
        if value is not None:
            overrides.append(Parameter(name, value=value))
    return overrides


def main(argv: Sequence[str] | None = None) -> int:
    from hop_ros.nodes.common import run_node

    def options(rest):
        return {'parameter_overrides': _parse_cli(rest)}, 'events'

    return run_node(Recorder, argv, name=RECORDER, options=options)


if __name__ == '__main__':
    sys.exit(main())
