"""recorder: record topics of the live graph into a rosbag2 MCAP bag.

Subscriptions are raw (the CDR bytes are written as received, never deserialized) and run on
the EventsExecutor, the fastest way for a Python subscriber to drain DDS here. Topics are
discovered from the graph every ``discovery_period`` seconds, so publishers may start after the
recorder. Subscription QoS is adapted to the publishers' offers the way rosbag2 does it
(reliable only if every publisher is, transient-local only if every publisher is); the offers
are stored in the bag so the player can offer the same.

SIGINT/SIGTERM only set a flag (our own handlers, not rclpy's): a signal never interrupts a
write half-way, and the bag is finished (last chunk, index, metadata.yaml) before exit.

    recorder [-o DIR] [--topics T ...] [--compression zstd|lz4|none] [--max-chunk-interval S]
             [--chunk-size BYTES] [--split-size BYTES] [--split-duration S]
             [--qos-history keep_all|keep_last] [--qos-depth N] [--ros-args ...]
"""

from __future__ import annotations

import argparse
import fnmatch
import signal
import sys
import time
from collections.abc import Sequence

from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)
from rclpy.task import Future

from hop_ros.bag import metadata as md
from hop_ros.bag.errors import BagError
from hop_ros.bag.writer import COMPRESSIONS, DEFAULT_CHUNK_SIZE, BagWriter
from hop_ros.interfaces import SUITE_TOPICS
from hop_ros.nodes.common import declare_string, descriptor

QOS_HISTORIES = ('keep_all', 'keep_last')

_NS_PER_S = 1_000_000_000
# rmw's infinite duration (sec 9223372036, nsec 854775807) as one integer of nanoseconds.
_INFINITE_NS = md.INFINITE['sec'] * _NS_PER_S + md.INFINITE['nsec']


def _duration_dict(duration) -> dict:
    ns = int(duration.nanoseconds)
    if ns <= 0 or ns >= _INFINITE_NS:
        return dict(md.INFINITE)
    return {'sec': ns // _NS_PER_S, 'nsec': ns % _NS_PER_S}


def qos_to_dict(qos: QoSProfile) -> dict:
    """An offered QoS profile in rosbag2's metadata form."""
    return {
        'history': qos.history.name.lower(),
        'depth': int(qos.depth),
        'reliability': qos.reliability.name.lower(),
        'durability': qos.durability.name.lower(),
        'deadline': _duration_dict(qos.deadline),
        'lifespan': _duration_dict(qos.lifespan),
        'liveliness': qos.liveliness.name.lower(),
        'liveliness_lease_duration': _duration_dict(qos.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(qos.avoid_ros_namespace_conventions),
    }


def import_message_type(type_name: str):
    pkg, kind, name = type_name.split('/')
    module = __import__(f'{pkg}.{kind}', fromlist=[name])
    return getattr(module, name)


class Recorder(Node):
    """Subscribes (raw) to the chosen topics and writes every message into one BagWriter."""

    def __init__(self, **kwargs):
        super().__init__('recorder', **kwargs)
        self._declare()
        p = self._params()
        self._patterns = [self.resolve_topic_name(t) if not any(c in t for c in '*?[')
                          else ('/' + t if not t.startswith('/') else t)
                          for t in (p['topics'] or SUITE_TOPICS)]
        self._depth = p['qos_depth']
        self._keep_all = p['qos_history'] == 'keep_all'
        self.drain_time = p['stop_drain']
        # Completed when recording cannot go on (run_node then ends the spin); exit_status is
        # what the process returns.
        self.done = Future()
        self.exit_status = 0
        output = p['output'] or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
        self.writer = BagWriter(
            output, compression=p['compression'], chunk_size=p['chunk_size'],
            max_chunk_interval=p['max_chunk_interval'],
            split_size=p['split_size'] or None, split_duration=p['split_duration'] or None)
        self._subscriptions_by_topic: dict[str, object] = {}
        self.get_logger().info(f'recording into {self.writer.path} '
                               f'(topics: {", ".join(self._patterns)})')
        self._discover()
        self.create_timer(p['discovery_period'], self._discover)
        # Chunks of an idle topic still close on time; the same tick notices a stop request.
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
            'look for new topics this often [s]', floats=(0.01, 60.0)))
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
                 'split_size', 'split_duration', 'discovery_period', 'qos_depth', 'stop_drain',
                 'qos_history')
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
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subscriptions_by_topic or not self._wanted(topic):
                continue
            if len(types) != 1:
                self.get_logger().warning(f'{topic}: {len(types)} types on the graph '
                                          f'({", ".join(types)}); not recorded')
                self._subscriptions_by_topic[topic] = None
                continue
            offers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offers:
                continue  # only subscribers so far: nothing to record yet
            self._subscribe(topic, types[0], offers)

    def _subscribe(self, topic: str, type_name: str, offers: list[QoSProfile]) -> None:
        try:
            msg_type = import_message_type(type_name)
            self.writer.add_topic(topic, type_name, [qos_to_dict(q) for q in offers])
        except (BagError, ImportError, AttributeError, ValueError) as exc:
            self.get_logger().error(f'{topic}: cannot record type {type_name} ({exc})')
            self._subscriptions_by_topic[topic] = None
            return
        reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers)
        latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_ALL if self._keep_all and reliable
            else HistoryPolicy.KEEP_LAST, depth=self._depth,
            reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
            durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)
        write = self.writer.write

        now = time.time_ns

        def on_message(data: bytes) -> None:
            if self.done.done():
                return
            # Receive time is taken here: EventsExecutor fails ("null argument to internal
            # routine") on raw subscriptions whose callback asks for the MessageInfo.
            try:
                write(topic, data, now())
            except OSError as exc:
                self._write_failed(exc)

        self._subscriptions_by_topic[topic] = self.create_subscription(
            msg_type, topic, on_message, qos, raw=True)
        self.get_logger().info(f'subscribed to {topic} [{type_name}]')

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
        self.get_logger().error(f'cannot write {self.writer.path}: {exc.strerror or exc}; '
                                f'stopping (the bag keeps what was written before)')
        self.exit_status = 1
        self.done.set_result('write failed')

    def finish_run(self, executor) -> None:
        """After the stop signal: messages DDS already delivered are still written.

        A second SIGINT/SIGTERM meanwhile is ignored (as during run_node's teardown, which
        follows): the default handlers would raise inside a write callback (a half-written
        chunk) or, for SIGTERM, end the process with the bag unfinished.
        """
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        executor.spin_until_future_complete(Future(), timeout_sec=self.drain_time)

    def destroy_node(self) -> None:
        # A bag is only complete (summary, metadata.yaml) once closed.
        self.close_bag()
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

    return run_node(Recorder, argv, name='recorder', options=options)


if __name__ == '__main__':
    sys.exit(main())
