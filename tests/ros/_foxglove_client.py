"""A Foxglove WebSocket client for tests and benchmarks: what the Foxglove app does, minus the UI.

It speaks the protocol from the wire up with ``websockets`` (no foxglove code): offers the
subprotocols the app offers, reads ``serverInfo`` and ``advertise``, sends ``subscribe``, and
splits binary ``MessageData`` frames (opcode 1, uint32 subscription id, uint64 log time, payload;
little endian) into (topic, log time, payload bytes).
"""

from __future__ import annotations

import json
import re
import struct
import time
from dataclasses import dataclass, field

from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidStatus
from websockets.sync.client import ClientConnection, connect

# What the Foxglove app offers; the SDK's server accepts the first.
APP_SUBPROTOCOLS = ('foxglove.sdk.v1', 'foxglove.websocket.v1')
MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')
# foxglove-sdk sends a client a channel's advertise before it registers the channel for that
# client (ConnectedClient::advertise_channels: send, then insert), so a subscribe sent the
# instant the advertise arrives can be refused with this status. The channel is still
# advertised, so the client subscribes again, as it would after any refused subscription.
_UNKNOWN_CHANNEL = re.compile(r'Unknown channel ID: (\d+)')


@dataclass
class Received:
    topic: str
    log_time: int
    data: bytes


@dataclass
class FoxgloveClient:
    url: str
    ws: ClientConnection
    server_info: dict | None = None
    channels: dict[int, dict] = field(default_factory=dict)        # id -> advertised channel
    subscriptions: dict[int, int] = field(default_factory=dict)    # subscription id -> channel
    messages: list[Received] = field(default_factory=list)
    texts: list[dict] = field(default_factory=list)

    @classmethod
    def connect(cls, url: str, timeout: float, subprotocols=APP_SUBPROTOCOLS) -> 'FoxgloveClient':
        """Connect, retrying while the server is not listening yet (bounded by ``timeout``)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                # No keepalive pings: a client that stops reading (a frozen viewer, on
                # purpose in the tests) must stay connected as the app's does.
                ws = connect(url, subprotocols=list(subprotocols), max_size=None, proxy=None,
                             compression=None, ping_interval=None, legacy=True,
                             open_timeout=max(0.5, deadline - time.monotonic()))
                return cls(url, ws)
            except InvalidStatus:
                raise
            except (OSError, InvalidHandshake, TimeoutError):
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.1)

    @property
    def subprotocol(self) -> str | None:
        return self.ws.subprotocol

    def topic_channel(self, topic: str) -> dict | None:
        for channel in self.channels.values():
            if channel['topic'] == topic:
                return channel
        return None

    def pump(self, timeout: float = 0.1) -> bool:
        """Handle one frame if one arrives within ``timeout``; False on timeout."""
        try:
            frame = self.ws.recv(timeout=timeout)
        except TimeoutError:
            return False
        if isinstance(frame, bytes):
            op, sub, log_time = _HEADER.unpack_from(frame)
            if op == MESSAGE_DATA:
                channel = self.channels[self.subscriptions[sub]]
                self.messages.append(Received(channel['topic'], log_time,
                                              frame[_HEADER.size:]))
            return True
        msg = json.loads(frame)
        self.texts.append(msg)
        if msg['op'] == 'serverInfo':
            self.server_info = msg
        elif msg['op'] == 'advertise':
            for channel in msg['channels']:
                self.channels[channel['id']] = channel
        elif msg['op'] == 'unadvertise':
            for cid in msg['channelIds']:
                self.channels.pop(cid, None)
        elif msg['op'] == 'status':
            refused = _UNKNOWN_CHANNEL.fullmatch(msg.get('message', ''))
            if refused and int(refused.group(1)) in self.channels:
                self._send_subscribe([sub for sub, cid in self.subscriptions.items()
                                      if cid == int(refused.group(1))])
        return True

    def wait_for(self, predicate, timeout: float) -> bool:
        """Pump frames until ``predicate()`` holds (bounded by ``timeout``)."""
        deadline = time.monotonic() + timeout
        while not predicate():
            if time.monotonic() > deadline:
                return False
            try:
                self.pump(min(0.2, max(0.01, deadline - time.monotonic())))
            except ConnectionClosed:
                return predicate()
        return True

    def subscribe(self, *topics: str) -> None:
        subs = []
        for topic in topics:
            channel = self.topic_channel(topic)
            if channel is None:
                raise KeyError(f'{topic} not advertised (have: '
                               f'{sorted(c["topic"] for c in self.channels.values())})')
            sub_id = len(self.subscriptions) + 1
            self.subscriptions[sub_id] = channel['id']
            subs.append(sub_id)
        self._send_subscribe(subs)

    def _send_subscribe(self, sub_ids: list[int]) -> None:
        self.ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': sub, 'channelId': self.subscriptions[sub]} for sub in sub_ids]}))

    def of(self, topic: str) -> list[Received]:
        return [m for m in self.messages if m.topic == topic]

    def close(self) -> None:
        self.ws.close()
