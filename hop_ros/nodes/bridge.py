"""bridge: every topic of the run, live, over the Foxglove WebSocket protocol (foxglove-sdk).

What foxglove_bridge does for a ROS graph, for ours: each topic on the graph (discovered every
``discovery_period`` s, as the recorder does, once a publisher's offered QoS is known) becomes a
channel with message encoding ``cdr`` and a ``ros2msg`` schema -- the dependency-expanded .msg text
rosbag2 stores (:func:`hop_ros.bag.typesupport.message_definition`) -- and raw CDR bytes from raw
rclpy subscriptions are logged to it unchanged. The Foxglove app connects to ``ws://HOST:PORT``
(the SDK negotiates the subprotocol ``foxglove.sdk.v1``).

Two kinds of topic, told apart by the publishers' offered durability (as the recorder does):

* **volatile** (the 1 kHz state, clock, forces, activation, /joint_states): subscribed to only
  while a client subscribes to its channel (as foxglove_bridge does), with depth 1 (reliable if
  every publisher is), so an idle bridge costs the loop nothing and a busy one never makes a
  (KEEP_LAST) publisher wait; and decimated to at most ``max_rate`` messages per second of wall
  time per topic. A message that falls inside the interval is held and sent when it ends unless
  a newer one replaced it, so the latest value of every topic always reaches the viewer.
* **durable** (transient-local: apex/release events, pairs, the return map, the markers,
  /rosout): always subscribed (transient-local: the bridge gets what was published before it
  started), never decimated, and kept (the last ``history`` per topic) to be re-sent to a
  client when it subscribes -- a viewer that connects late, or reconnects after falling behind,
  gets every event since the start, once, in order.

Queues: the SDK keeps one outgoing queue of ``backlog`` messages per client and drops the oldest
data message when it is full, whatever its topic; a slow client therefore never slows the loop.
Decimation keeps the volatile traffic small (topics x max_rate messages/s), so a client has to
stall for about ``backlog / (topics x max_rate)`` s before anything of it, events included, is
dropped -- and a reconnect re-sends all durable messages. See docs/viewing.md.

Thread safety: the SDK calls the listener from its own threads. The per-client durable traffic
(history replay on subscribe and live durable messages) goes through one lock, so a subscribing
client gets each durable message exactly once, either replayed or live. ROS subscriptions are
only created and destroyed in the executor's thread (a timer applies what the listener asked).

Per-client targeting uses ``Channel.log(..., sink_id=client.id)``: foxglove-sdk 0.30.3's Python
``Client`` exposes only ``id``, and a WebSocket client's sink id equals it as long as the process
has no other sink (this node creates none); tests/ros/test_bridge.py checks the exactly-once
delivery to two clients.
"""

from __future__ import annotations

import fnmatch
import sys
import threading
import time
from collections import deque
from dataclasses import dataclass, field

import foxglove
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from hop_ros.bag.errors import BagError
from hop_ros.bag.typesupport import message_definition
from hop_ros.interfaces import EVENT_DEPTH, FOXGLOVE_PORT
from hop_ros.nodes.common import (StartupError, declare_float, declare_int, declare_string,
                                  descriptor, run_node)
from hop_ros.nodes.recorder import import_message_type

SUBPROTOCOL = 'foxglove.sdk.v1'
FLUSH_PERIOD = 0.05  # [s] held (decimated) messages go out, subscriptions follow the clients



def _volatile_qos(reliable: bool) -> QoSProfile:
    # Depth 1: only the newest sample is of use to a decimating reader, and a KEEP_LAST writer
    # never waits for a reader (reliable or not) that is behind.
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


@dataclass
class _Topic:
    """One ROS topic served as one Foxglove channel."""

    name: str
    type_name: str
    msg_type: type
    channel: foxglove.Channel
    durable: bool = False
    reliable: bool = True                           # every publisher offers reliable
    history: deque = field(default_factory=deque)  # durable: (cdr bytes, log time ns)
    clients: set[int] = field(default_factory=set)  # Foxglove clients subscribed to it
    subscription: object = None
    next_ns: int = 0                                # volatile: earliest next send (wall, ns)
    held: bytes | None = None                       # volatile: newest message not yet sent


class _Listener:
    """foxglove.websocket.ServerListener: hands subscriptions to the node (SDK threads)."""

    def __init__(self, node: 'BridgeNode') -> None:
        self._node = node

    def on_subscribe(self, client, channel) -> None:
        self._node.client_subscribed(client.id, channel.id)

    def on_unsubscribe(self, client, channel) -> None:
        self._node.client_unsubscribed(client.id, channel.id)


class BridgeNode(Node):

    def __init__(self, **kwargs):
        super().__init__('bridge', **kwargs)
        port = declare_int(self, 'port', FOXGLOVE_PORT, 0, 65535,
                           'TCP port of the WebSocket server (0 = any free port, logged).',
                           read_only=True)
        host = declare_string(self, 'host', '127.0.0.1',
                              'Address to listen on (127.0.0.1 = this machine only).',
                              read_only=True)
        self._patterns = [p for p in self.declare_parameter('topics', [''], descriptor(
            'Topics to serve (globs allowed; empty = every topic of the graph).',
            ptype=ParameterType.PARAMETER_STRING_ARRAY)).value if p]
        max_rate = declare_float(self, 'max_rate', 100.0, 0.0, 1e6,
                                 'Most messages per second of wall time per volatile topic '
                                 '(0 = every message).', read_only=True)
        backlog = declare_int(self, 'backlog', 65536, 16, 10_000_000,
                              'Outgoing messages queued per client before the oldest is '
                              'dropped (the SDK\'s message_backlog_size).', read_only=True)
        # Not the publishers' offered depth: the graph reports depth 0 (history unknown) for
        # Fast DDS publishers (foxglove_bridge notes the same of some RMWs).
        self._history = declare_int(self, 'history', EVENT_DEPTH, 1, 10_000_000,
                                    'Durable messages kept per topic for clients that subscribe '
                                    'late (the events of a whole run).', read_only=True)
        discovery = declare_float(self, 'discovery_period', 0.25, 0.01, 60.0,
                                  'Look for new topics this often [s].', read_only=True)
        self._period_ns = int(1e9 / max_rate) if max_rate > 0 else 0
        self._patterns = [self.resolve_topic_name(p) if not any(c in p for c in '*?[')
                          else ('/' + p if not p.startswith('/') else p)
                          for p in self._patterns]

        self._lock = threading.Lock()
        self._topics: dict[str, _Topic] = {}
        self._by_channel: dict[int, _Topic] = {}
        self._skipped: set[str] = set()
        self._foxglove = foxglove.Context()
        try:
            self._server = foxglove.start_server(
                name='hop_ros', host=host, port=port, server_listener=_Listener(self),
                message_backlog_size=backlog, context=self._foxglove)
        except RuntimeError as exc:
            reason = str(exc).removeprefix('FoxgloveError: ')
            raise StartupError(f'host={host!r} port={port}: cannot serve the Foxglove '
                               f'WebSocket ({reason}); expected a free port on a local '
                               f'address') from None
        self.port = self._server.port
        self.get_logger().info(
            f'serving {", ".join(self._patterns) or "every topic"} on ws://{host}:{self.port} '
            f'(Foxglove WebSocket, {SUBPROTOCOL}; volatile topics at <= '
            f'{max_rate:g} Hz per topic, {backlog} messages queued per client)')
        self._discover()
        self.create_timer(discovery, self._discover)
        self.create_timer(FLUSH_PERIOD, self._flush)

    # -- graph -----------------------------------------------------------------------------

    def _wanted(self, topic: str) -> bool:
        return not self._patterns or any(fnmatch.fnmatchcase(topic, p) for p in self._patterns)

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._skipped or not self._wanted(topic):
                continue
            offers = [info.qos_profile for info in self.get_publishers_info_by_topic(topic)]
            if not offers:
                continue  # only subscribers so far: no QoS to adapt to, nothing to serve
            durable = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offers)
            known = self._topics.get(topic)
            if known is None:
                self._add_topic(topic, types, offers, durable)
            elif durable and not known.durable:
                # A durable writer was found after a volatile-looking start (rosbag2#967):
                # resubscribe transient-local so its history is not lost.
                self._make_durable(known)

    def _add_topic(self, topic: str, types: list[str], offers, durable: bool) -> None:
        if len(types) != 1:
            self.get_logger().warning(f'{topic}: {len(types)} types on the graph '
                                      f'({", ".join(types)}); not served')
            self._skipped.add(topic)
            return
        type_name = types[0]
        try:
            msg_type = import_message_type(type_name)
            schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                     data=message_definition(type_name).encode())
        except (BagError, ImportError, AttributeError, ValueError) as exc:
            self.get_logger().error(f'{topic}: cannot serve type {type_name} ({exc})')
            self._skipped.add(topic)
            return
        channel = foxglove.Channel(topic, message_encoding='cdr', schema=schema,
                                   context=self._foxglove)
        entry = _Topic(topic, type_name, msg_type, channel,
                       reliable=all(q.reliability == ReliabilityPolicy.RELIABLE for q in offers))
        with self._lock:
            self._topics[topic] = entry
            self._by_channel[channel.id()] = entry
        if durable:
            self._make_durable(entry)
        self.get_logger().info(f'serving {topic} [{type_name}, '
                               f'{"durable" if durable else "volatile"}]')

    def _make_durable(self, entry: _Topic) -> None:
        depth = self._history
        with self._lock:
            entry.durable = True
            entry.history = deque(entry.history, maxlen=depth)
            entry.held = None
        if entry.subscription is not None:
            self.destroy_subscription(entry.subscription)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                         reliability=ReliabilityPolicy.RELIABLE if entry.reliable
                         else ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        entry.subscription = self.create_subscription(
            entry.msg_type, entry.name, self._durable_callback(entry), qos, raw=True)

    # -- messages --------------------------------------------------------------------------
    # No logging in these callbacks: the bridge serves /rosout too.

    def _durable_callback(self, entry: _Topic):
        lock, log = self._lock, entry.channel.log

        def on_message(data: bytes) -> None:
            stamp = time.time_ns()
            with lock:
                entry.history.append((data, stamp))
                for client in entry.clients:
                    log(data, log_time=stamp, sink_id=client)
        return on_message

    def _volatile_callback(self, entry: _Topic):
        def on_message(data: bytes) -> None:
            now = time.time_ns()
            if self._due(entry, now):
                entry.held = None
                self._send(entry, data, now)
            else:
                entry.held = data
        return on_message

    def _due(self, entry: _Topic, now: int) -> bool:
        """Whether a volatile message may go out at wall time ``now``: one per period (a wall
        clock that stepped back starts a new period)."""
        return now >= entry.next_ns or now < entry.next_ns - self._period_ns

    def _send(self, entry: _Topic, data: bytes, now: int) -> None:
        # The frame's log time is the instant decimation decided on, on the same clock: frames
        # a client sees are a period apart however late the SDK gets to them.
        entry.next_ns = now + self._period_ns
        entry.channel.log(data, log_time=now)

    def _flush(self) -> None:
        """Held volatile messages whose interval ended go out; subscriptions follow demand."""
        with self._lock:
            volatile = [t for t in self._topics.values() if not t.durable]
            demand = {t.name: bool(t.clients) for t in volatile}
        for entry in volatile:
            if demand[entry.name] and entry.subscription is None:
                entry.next_ns = 0
                entry.subscription = self.create_subscription(
                    entry.msg_type, entry.name, self._volatile_callback(entry),
                    _volatile_qos(entry.reliable), raw=True)
            elif not demand[entry.name] and entry.subscription is not None:
                self.destroy_subscription(entry.subscription)
                entry.subscription, entry.held = None, None
            held, now = entry.held, time.time_ns()
            if held is not None and self._due(entry, now):
                entry.held = None
                self._send(entry, held, now)

    # -- clients (called from the SDK's threads) -------------------------------------------

    def client_subscribed(self, client: int, channel: int) -> None:
        with self._lock:
            entry = self._by_channel.get(channel)
            if entry is None:
                return
            entry.clients.add(client)
            for data, stamp in entry.history:   # empty for a volatile topic
                entry.channel.log(data, log_time=stamp, sink_id=client)

    def client_unsubscribed(self, client: int, channel: int) -> None:
        with self._lock:
            entry = self._by_channel.get(channel)
            if entry is not None:
                entry.clients.discard(client)

    # -- lifecycle -------------------------------------------------------------------------

    def destroy_node(self) -> None:
        server, self._server = getattr(self, '_server', None), None
        if server is not None:
            server.stop()
        super().destroy_node()


def main(args=None):
    sys.exit(run_node(BridgeNode, args, name='bridge'))


if __name__ == '__main__':
    main()
