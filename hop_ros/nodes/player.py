"""player: replay a bag's topics onto the graph, paced by their recorded (log) times.

Each topic is offered with the QoS its publishers offered when it was recorded (as rosbag2 does:
the recorded profile if all publishers agreed, else the default), typed by the schema stored in
the bag's files. A reliable topic keeps every sample until each subscriber has it (KEEP_ALL
history, unless ``qos_depth`` is set): a subscriber slower than the replay slows the replay
instead of losing messages, and at the end the player waits (``wait_for_all_acked``, 5 s by
default) until each has acknowledged the last ones, with one warning if one has not. A damaged
chunk is skipped with one warning. With ``clock`` > 0 the player publishes ``/clock`` at that rate with the playback time (the bag's log time), so
nodes with ``use_sim_time`` follow the bag; a recorded ``/clock`` topic is then not replayed,
so there is one time source. ``message_order`` ``sent`` replays and paces by publish time
instead of log time, as ``ros2 bag play --message-order sent`` does. The bytes published are the
recorded CDR bytes, never re-serialized.

    player BAG [--rate R] [--loop] [--topics T ...] [--start-offset S] [--clock HZ]
               [--delay S] [--wait-for-subscribers N] [--allow-truncated]
               [--message-order received|sent] [--wait-for-all-acked MS] [--ros-args ...]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence

import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile

from hop_ros.bag.errors import BagError
from hop_ros.bag.metadata import replay_qos
from hop_ros.bag.reader import TopicSpec, bag_topics, in_publish_order, read_bag
from hop_ros.bag.typesupport import import_message_type
from hop_ros.interfaces import CLOCK_TOPIC, MESSAGE_ORDERS, PLAYER
from hop_ros.nodes.common import (check_parameter_overrides, declare_string, descriptor, flush,
                                  profile, rcl_error)

# A KEEP_ALL writer refuses a sample while its history is full of unacknowledged ones: wait
# this long, then offer it again (the subscriber is catching up).
BACKPRESSURE_WAIT = 0.0005
# At the end: how long reliable subscribers get to acknowledge the last messages by default
# [ms] (rosbag2 waits not at all), and how often a wait looks at Ctrl-C [s].
ACK_WAIT_MS = 5000
ACK_SLICE = 0.1


def publisher_qos(offers: list[dict], depth: int = 0) -> QoSProfile:
    """The profile a replayed topic is offered with: as recorded, lossless when reliable."""
    qos = profile(replay_qos(offers, depth))
    if qos.reliability.name == 'RELIABLE' and not depth:
        qos.history = HistoryPolicy.KEEP_ALL
    return qos


class Player(Node):
    """Publishes a bag's messages at their recorded pace (times ``rate``)."""

    def __init__(self, **kwargs):
        super().__init__(PLAYER, **kwargs)
        self._declare()
        check_parameter_overrides(self)
        p = {n: self.get_parameter(n).value for n in (
            'bag', 'rate', 'loop', 'topics', 'start_offset', 'clock', 'delay',
            'wait_for_subscribers', 'wait_timeout', 'allow_truncated', 'qos_depth',
            'message_order', 'wait_for_all_acked')}
        if not p['bag']:
            raise BagError('parameter bag is empty: expected a bag directory or .mcap file')
        self.p = p
        wanted = [t for t in (p['topics'] or []) if t]
        self._wanted = {self.resolve_topic_name(t) for t in wanted} or None
        specs = bag_topics(p['bag'], allow_truncated=p['allow_truncated'],
                           warn=self.get_logger().warning)
        if self._wanted:
            unknown = sorted(self._wanted - {s.name for s in specs})
            if unknown:
                raise BagError(f'topics {", ".join(unknown)}: not in bag {p["bag"]} (it has '
                               f'{", ".join(s.name for s in specs)})')
        self._pubs: dict[str, object] = {}
        self._warned: set[str] = set()
        for spec in specs:
            if self._wanted is not None and spec.name not in self._wanted:
                continue
            if p['clock'] > 0 and spec.name == CLOCK_TOPIC:
                self.get_logger().info('not replaying the recorded /clock: publishing our own')
                continue
            self._add_publisher(spec)
        self._clock_pub = None
        if p['clock'] > 0:
            from rosgraph_msgs.msg import Clock
            self._clock_msg = Clock()
            self._clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, 10)

    def _declare(self) -> None:
        d = descriptor
        self.declare_parameter('bag', '', d('bag directory or .mcap file to replay'))
        self.declare_parameter('rate', 1.0, d('playback speed factor', floats=(0.001, 1000.0)))
        self.declare_parameter('loop', False, d('start over at the end'))
        self.declare_parameter('topics', [''], d('topics to replay (empty = all)',
                                                 ptype=ParameterType.PARAMETER_STRING_ARRAY))
        self.declare_parameter('start_offset', 0.0, d('skip this many seconds of the bag',
                                                      floats=(0.0, 1e9)))
        self.declare_parameter('clock', 0.0, d('publish /clock at this rate [Hz] (0 = off)',
                                               floats=(0.0, 10000.0)))
        self.declare_parameter('delay', 0.0, d('wait this long before playing [s]',
                                               floats=(0.0, 3600.0)))
        self.declare_parameter('wait_for_subscribers', 0, d(
            'before playing, wait until this many subscriptions (summed over the replayed '
            'topics) have matched', ints=(0, 10000)))
        self.declare_parameter('wait_timeout', 10.0, d('give up waiting for subscribers [s]',
                                                       floats=(0.0, 3600.0)))
        self.declare_parameter('allow_truncated', False, d(
            'replay the readable prefix of files a killed recorder left unfinished'))
        self.declare_parameter('qos_depth', 0, d('publisher depth (0 = as recorded)',
                                                 ints=(0, 1_000_000)))
        self.declare_parameter('wait_for_all_acked', ACK_WAIT_MS, d(
            'at the end, wait this long [ms] until every reliable subscriber has acknowledged '
            'every message (0 = until they have, -1 = not at all), as ros2 bag play '
            '--wait-for-all-acked', ints=(-1, 86_400_000)))
        declare_string(self, 'message_order', MESSAGE_ORDERS[0],
                       'replay by log (received) or publish (sent) time', choices=MESSAGE_ORDERS)

    def _add_publisher(self, spec: TopicSpec) -> None:
        try:
            msg_type = import_message_type(spec.type_name)
        except BagError as exc:
            self.get_logger().warning(f'{spec.name}: {exc}; not replayed')
            return
        qos = publisher_qos(spec.offered_qos_profiles, self.p['qos_depth'])
        self._pubs[spec.name] = self.create_publisher(msg_type, spec.name, qos)

    # -- playback ------------------------------------------------------------------------------

    def _matched(self) -> int:
        return sum(pub.get_subscription_count() for pub in self._pubs.values())

    def wait_to_start(self) -> None:
        need = self.p['wait_for_subscribers']
        deadline = time.monotonic() + self.p['wait_timeout']
        while need and self._matched() < need and time.monotonic() < deadline and rclpy.ok():
            time.sleep(0.01)
        if need and self._matched() < need:
            self.get_logger().warning(f'only {self._matched()} of {need} subscriptions matched '
                                      f'after {self.p["wait_timeout"]} s; playing anyway')
        if self.p['delay']:
            time.sleep(self.p['delay'])

    def _publish_clock(self, bag_ns: int) -> None:
        # Within a pass bag time only moves forward (sleep overshoot must not step it back).
        if bag_ns <= self._last_clock:
            return
        self._last_clock = bag_ns
        self._clock_msg.clock.sec, self._clock_msg.clock.nanosec = divmod(bag_ns, 1_000_000_000)
        self._clock_pub.publish(self._clock_msg)

    def play_once(self) -> int:
        """One pass over the bag; returns the number of messages published."""
        rate = self.p['rate']
        clock_period = 1.0 / self.p['clock'] if self.p['clock'] > 0 else None
        topics = list(self._pubs)
        # A damaged chunk is reported once per bag, not once per loop.
        messages = read_bag(self.p['bag'], topics=topics,
                            allow_truncated=self.p['allow_truncated'],
                            skip_damaged=self._warn_once)
        by_sent = self.p['message_order'] == 'sent'
        if by_sent:
            messages = in_publish_order(messages)
        start_ns = None
        first_ns = None
        wall0 = 0.0
        next_clock = 0.0
        sent = 0
        self._last_clock = -1
        for msg in messages:
            if not rclpy.ok():
                break
            t_ns = msg.publish_time_ns if by_sent else msg.log_time_ns
            if first_ns is None:
                first_ns = t_ns
                start_ns = first_ns + int(self.p['start_offset'] * 1e9)
                wall0 = time.monotonic()
                next_clock = wall0
            if t_ns < start_ns:
                continue
            target = wall0 + (t_ns - start_ns) / 1e9 / rate
            while True:
                now = time.monotonic()
                if clock_period is not None and now >= next_clock:
                    # Playback time never passes the message still to be published.
                    self._publish_clock(min(t_ns,
                                            start_ns + int((now - wall0) * rate * 1e9)))
                    next_clock += clock_period
                    if next_clock < now:
                        next_clock = now + clock_period
                if now >= target:
                    break
                wake = target if clock_period is None else min(target, next_clock)
                time.sleep(max(0.0, wake - now))
            if clock_period is not None:
                # The clock never runs behind a message it is about to carry.
                self._publish_clock(t_ns)
            self._publish(self._pubs[msg.topic], msg.data)
            sent += 1
        return sent

    def _warn_once(self, text: str) -> None:
        if text not in self._warned:
            self._warned.add(text)
            self.get_logger().warning(text)

    @staticmethod
    def _publish(pub, data: bytes) -> None:
        while True:
            try:
                pub.publish(data)
                return
            except rcl_error():
                # Backpressure of a KEEP_ALL writer, not a failure: offer it again shortly.
                if not rclpy.ok():
                    return
                time.sleep(BACKPRESSURE_WAIT)

    def finish(self) -> None:
        """Give reliable subscribers the time ``wait_for_all_acked`` to receive the last
        messages; one warning if some had not."""
        ms = self.p['wait_for_all_acked']
        if ms < 0:
            return
        end = math.inf if ms == 0 else time.monotonic() + ms / 1000
        # In slices, so that Ctrl-C ends even an unbounded wait.
        while rclpy.ok():
            left = end - time.monotonic()
            if left <= 0:
                break
            try:
                if flush(self, min(left, ACK_SLICE)):
                    return
            except Exception:  # noqa: BLE001 - best-effort on the way out
                return
        if rclpy.ok():
            self.get_logger().warning(
                f'not every subscriber had acknowledged every message after {ms} ms: the last '
                f'ones may not have arrived (--wait-for-all-acked MS; 0 waits until they have)')


def _parse_cli(argv: Sequence[str]) -> list:
    from rclpy.parameter import Parameter
    parser = argparse.ArgumentParser(prog='player', description=__doc__.split('\n\n')[0])
    parser.add_argument('bag', nargs='?')
    parser.add_argument('--rate', type=float)
    parser.add_argument('--loop', action='store_true', default=None)
    parser.add_argument('--topics', nargs='+')
    parser.add_argument('--start-offset', type=float)
    parser.add_argument('--clock', type=float, nargs='?', const=100.0,
                        help='publish /clock (default 100 Hz)')
    parser.add_argument('--delay', type=float)
    parser.add_argument('--wait-for-subscribers', type=int)
    parser.add_argument('--wait-timeout', type=float)
    parser.add_argument('--allow-truncated', action='store_true', default=None)
    parser.add_argument('--qos-depth', type=int)
    parser.add_argument('--message-order', choices=MESSAGE_ORDERS)
    parser.add_argument('--wait-for-all-acked', type=int, metavar='MS')
    args = parser.parse_args(argv)
    return [Parameter(name, value=value) for name, value in vars(args).items()
            if value is not None]


def main(argv: Sequence[str] | None = None) -> int:
    from rclpy.utilities import remove_ros_args

    from hop_ros import rosenv
    from hop_ros.nodes.common import user_errors
    argv = list(sys.argv if argv is None else argv)
    try:
        rest = remove_ros_args(argv)[1:]
        overrides = _parse_cli(rest)
        rosenv.remove_empty_ports()
        rclpy.init(args=argv)
    except Exception as exc:  # noqa: BLE001 - a malformed --ros-args line is a user error
        print(f'player: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    node = None
    try:
        node = Player(parameter_overrides=overrides)
        node.wait_to_start()
        total = 0
        while rclpy.ok():
            sent = node.play_once()
            total += sent
            if not node.p['loop'] or sent == 0:
                break
        node.finish()
        node.get_logger().info(f'played {total} messages from {node.p["bag"]}')
        return 0
    except user_errors() as exc:  # a bad bag or parameter value: one line, exit status 2
        print(f'player: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
