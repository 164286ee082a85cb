"""The Foxglove bridge with a real WebSocket client: what the Foxglove app receives, decoded.

One lockstep run (the loop's four node processes with their config files, plus the bridge) is
watched live by a client that subscribes before the run starts, while a second client is
connected and subscribed but never reads; clients that connect after the run ended follow. The
client (tests/ros/_foxglove_client.py) speaks the protocol itself with ``websockets``; frames are
decoded with rclpy's own CDR deserializer.
"""

from __future__ import annotations

import socket
import subprocess

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')
pytest.importorskip('foxglove')

from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402
from websockets.exceptions import InvalidStatus  # noqa: E402

from _foxglove_client import FoxgloveClient  # noqa: E402
from _processes import Processes  # noqa: E402
from hop_ros.bag.typesupport import message_definition  # noqa: E402
from hop_ros.interfaces import (APEX_EVENT, EVENT_TOPIC, PAIRS_TOPIC, RELEASE_EVENT,  # noqa: E402
                                RETURN_MAP_TOPIC, STATE_TOPIC)

WAIT = 60.0
HOPS = 6
MAX_RATE = 50.0
SERVING = r'on ws://127\.0\.0\.1:(\d+) '
STATE, EVENTS, PAIRS, MAP = (f'/{t}' for t in (STATE_TOPIC, EVENT_TOPIC, PAIRS_TOPIC,
                                               RETURN_MAP_TOPIC))
FINISHED = r'run finished: .* \(step (\d+);'


def _start_loop(procs: Processes, *bridge_args: str) -> int:
    """The three answering nodes and the bridge; returns the bridge's port."""
    procs.node('actuator', '-p', 'activation_source:=stamped')
    procs.node('activation_pattern')
    # min_pairs 1 and no window: the single perturbed pair (from the first release) is enough
    # for analysis/return_map to be published in a short run.
    procs.node('analysis', '-p', 'min_pairs:=1', '-p', 'fit_halfwidth:=0.0')
    procs.node('bridge', '-p', 'port:=0', *bridge_args)
    match = procs.wait_output('bridge', SERVING, WAIT)
    assert match, procs.outputs()
    return int(match.group(1))


# A node of the test's own that lets the simulator step (it waits for it by name) once the
# bridge subscribes to hopper/state. The bridge does that only when a client asks for the
# channel, and the channel exists only once the simulator publishes: the simulator's own gate
# counts the bridge's durable subscriptions, which are there from the start.
GATE = 'bridge_state_gate'


def _start_simulator(procs: Processes, *extra_wait: str) -> subprocess.Popen:
    nodes = ', '.join(['actuator', 'activation_pattern', 'analysis', 'bridge', *extra_wait])
    return procs.node('simulator', '-p', f'max_hops:={HOPS}', '-p', f'wait_for_nodes:=[{nodes}]')


def _bridge_reads_state(node) -> bool:
    return 'bridge' in {i.node_name for i in node.get_subscriptions_info_by_topic(STATE)}


def _events(client: FoxgloveClient) -> list[tuple[str, float, int]]:
    out = []
    for m in client.of(EVENTS):
        e = deserialize_message(m.data, JointState)
        out.append((e.name[0], e.position[0], e.header.stamp.sec * 10**9 + e.header.stamp.nanosec))
    return out


def _last_state_ns(client: FoxgloveClient) -> int | None:
    states = client.of(STATE)
    if not states:
        return None
    stamp = deserialize_message(states[-1].data, JointState).header.stamp
    return stamp.sec * 10**9 + stamp.nanosec


def _arrays(client: FoxgloveClient, topic: str) -> list[list[float]]:
    return [list(deserialize_message(m.data, Float64MultiArray).data) for m in client.of(topic)]


@pytest.fixture(scope='module')
def watched_run(tmp_path_factory):
    """A finished run, its live client, a stalled client, and the still-running bridge."""
    procs = Processes(tmp_path_factory.mktemp('bridge_run'))
    clients = []
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=procs.domain)
    gate = rclpy.create_node(GATE, context=context, start_parameter_services=False)
    try:
        port = _start_loop(procs, '-p', f'max_rate:={MAX_RATE}')
        url = f'ws://127.0.0.1:{port}'
        sim = _start_simulator(procs, GATE)
        live, stalled = (FoxgloveClient.connect(url, WAIT) for _ in range(2))
        clients += [live, stalled]
        for client in (live, stalled):
            assert client.wait_for(lambda c=client: all(
                c.topic_channel(t) for t in (STATE, EVENTS, PAIRS, MAP)), WAIT), \
                (sorted(ch['topic'] for ch in client.channels.values()), procs.outputs())
        # The frozen viewer subscribes to everything and reads frames (a refused subscription
        # is sent again, see _foxglove_client) until the bridge reads hopper/state for it, the
        # only subscriber so far; then it never reads another frame.
        stalled.subscribe(*sorted({ch['topic'] for ch in stalled.channels.values()}))
        assert stalled.wait_for(lambda: _bridge_reads_state(gate), WAIT), \
            (stalled.texts[-3:], procs.outputs())
        live.subscribe(STATE, EVENTS, PAIRS, MAP)
        gate.create_subscription(JointState, STATE, lambda _m: None, 1)   # the run starts
        assert sim.wait(WAIT) == 0, procs.outputs()
        steps = int(procs.wait_output('simulator', FINISHED, 1).group(1))
        # Everything the run published reaches the live client: every event (release + apexes),
        # every pair, the estimate after the last pair (no window: it fits all HOPS), and the
        # state of the last step the simulator published (held ones flush).
        assert live.wait_for(lambda: len(live.of(EVENTS)) >= HOPS + 1
                             and len(live.of(PAIRS)) >= HOPS
                             and _arrays(live, MAP)[-1:] and _arrays(live, MAP)[-1][0] == HOPS
                             and _last_state_ns(live) == (steps - 1) * 10**6, WAIT), \
            (len(live.messages), _events(live), procs.outputs())
        yield {'procs': procs, 'url': url, 'live': live, 'stalled': stalled, 'steps': steps,
               'clients': clients}
    finally:
        for client in clients:
            client.close()
        procs.stop_all()
        gate.destroy_node()
        context.try_shutdown()


def test_client_negotiates_the_sdk_subprotocol_and_gets_ros2msg_cdr_channels(watched_run):
    live = watched_run['live']
    assert live.subprotocol == 'foxglove.sdk.v1'
    assert live.server_info['op'] == 'serverInfo'
    channel = live.topic_channel(STATE)
    assert channel['encoding'] == 'cdr'
    assert channel['schemaEncoding'] == 'ros2msg'
    assert channel['schemaName'] == 'sensor_msgs/msg/JointState'
    assert channel['schema'] == message_definition('sensor_msgs/msg/JointState')


def test_hopper_state_frames_decode_as_joint_states_decimated_to_max_rate(watched_run):
    states = [(m.log_time, deserialize_message(m.data, JointState))
              for m in watched_run['live'].of(STATE)]
    assert len(states) >= 2
    stamps = np.array([s.header.stamp.sec * 10**9 + s.header.stamp.nanosec for _, s in states])
    assert all(s.name == ['hopper'] and s.header.frame_id == 'ground' for _, s in states)
    assert all(np.isfinite(s.position[0]) and s.position[0] > 0 for _, s in states)
    # Sim-time stamps of whole steps, in order: the frames are the simulator's own messages.
    assert np.all(np.diff(stamps) > 0) and np.all(stamps % 10**6 == 0)
    # Decimated: consecutive frames are at least 1/max_rate of wall time apart (the bridge's
    # log time), however fast the loop ran; and fewer frames than steps.
    gaps = np.diff([t for t, _ in states]) / 1e9
    assert gaps.min() >= 0.95 / MAX_RATE, gaps.min()
    assert len(states) < watched_run['steps']


def test_live_client_gets_every_event_pair_and_estimate_once(watched_run):
    live = watched_run['live']
    events = _events(live)
    assert [k for k, _, _ in events] == [RELEASE_EVENT] + [APEX_EVENT] * HOPS
    assert all(b[2] > a[2] for a, b in zip(events, events[1:]))   # in order, no repeats
    heights = [h for _, h, _ in events]
    assert _arrays(live, PAIRS) == [[a, b] for a, b in zip(heights, heights[1:])]
    # Estimates (n pairs fitted first): one per new pair once fitted, none repeated.
    counts = [m[0] for m in _arrays(live, MAP)]
    assert counts and counts == sorted(set(counts)) and counts[-1] <= HOPS


def test_late_clients_get_every_durable_message_once_in_order(watched_run):
    """After the run (the simulator is gone), each new client gets the whole history, once,
    and clients already subscribed get nothing twice."""
    live = watched_run['live']
    before = len(live.of(EVENTS)), len(live.of(PAIRS))
    late = []
    for _ in range(2):
        client = FoxgloveClient.connect(watched_run['url'], WAIT)
        watched_run['clients'].append(client)
        assert client.wait_for(lambda c=client: c.topic_channel(EVENTS) is not None
                               and c.topic_channel(PAIRS) is not None, WAIT)
        client.subscribe(EVENTS, PAIRS)
        assert client.wait_for(lambda c=client: len(c.of(EVENTS)) >= HOPS + 1
                               and len(c.of(PAIRS)) >= HOPS, WAIT), len(client.messages)
        late.append(client)
    # Nothing more arrives for anyone (a duplicate would come right behind the replay).
    for client in late + [live]:
        client.wait_for(lambda: False, 1.0)
    for client in late:
        assert _events(client) == _events(live)
        assert _arrays(client, PAIRS) == _arrays(live, PAIRS)
    assert (len(live.of(EVENTS)), len(live.of(PAIRS))) == before


def test_a_viewer_frozen_for_the_whole_run_still_gets_every_event(watched_run):
    """The fixture's run finished while a second client, subscribed to every topic, read
    nothing; the live client got everything meanwhile. Decimated, the whole run fits the
    frozen viewer's queue: when it wakes up, no event is missing and none is doubled."""
    stalled = watched_run['stalled']
    assert stalled.wait_for(lambda: len(stalled.of(EVENTS)) >= HOPS + 1, WAIT)
    stalled.wait_for(lambda: False, 1.0)
    assert _events(stalled) == _events(watched_run['live'])
    assert stalled.of(STATE)


def test_stalled_client_with_a_full_queue_loses_only_its_own_messages(tmp_path):
    """No decimation and a tiny per-client queue: the frozen viewer's queue overflows (the SDK
    drops its oldest messages); the run still ends, and a client that reconnects gets every
    event again."""
    procs = Processes(tmp_path)
    clients = []
    try:
        port = _start_loop(procs, '-p', 'max_rate:=0.0', '-p', 'backlog:=64')
        url = f'ws://127.0.0.1:{port}'
        sim = _start_simulator(procs)
        stalled = FoxgloveClient.connect(url, WAIT)
        clients.append(stalled)
        assert stalled.wait_for(lambda: stalled.topic_channel(STATE) is not None
                                and stalled.topic_channel(EVENTS) is not None, WAIT)
        stalled.subscribe(STATE, EVENTS)
        assert sim.wait(WAIT) == 0, procs.outputs()
        steps = int(procs.wait_output('simulator', FINISHED, 1).group(1))
        # Now read what the frozen viewer's queue kept: far fewer than the states published.
        stalled.wait_for(lambda: False, 2.0)
        assert len(stalled.of(STATE)) < steps - 1
        fresh = FoxgloveClient.connect(url, WAIT)
        clients.append(fresh)
        assert fresh.wait_for(lambda: fresh.topic_channel(EVENTS) is not None, WAIT)
        fresh.subscribe(EVENTS)
        assert fresh.wait_for(lambda: len(fresh.of(EVENTS)) >= HOPS + 1, WAIT)
        assert [k for k, _, _ in _events(fresh)] == [RELEASE_EVENT] + [APEX_EVENT] * HOPS
    finally:
        for client in clients:
            client.close()
        procs.stop_all()


def test_websocket_v1_only_client_is_refused_by_the_sdk(watched_run):
    """The SDK speaks foxglove.sdk.v1; a client offering only the older subprotocol gets 400
    (the Foxglove app offers both)."""
    with pytest.raises(InvalidStatus) as info:
        FoxgloveClient.connect(watched_run['url'], WAIT, subprotocols=('foxglove.websocket.v1',))
    assert info.value.response.status_code == 400


def test_port_in_use_is_one_line_and_exit_2(tmp_path):
    procs = Processes(tmp_path)
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        try:
            proc = procs.node('bridge', '-p', f'port:={port}')
            assert proc.wait(WAIT) == 2
        finally:
            procs.stop_all()
    lines = [ln for ln in procs.output('bridge').splitlines() if ln.strip()]
    assert len(lines) == 1 and f'port={port}' in lines[0] and 'in use' in lines[0], lines
    assert 'Traceback' not in procs.output('bridge')

