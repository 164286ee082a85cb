"""The analysis node over real DDS: pairs, the return-map estimate, parameters, the apex bag.

The test itself publishes the apex events (it plays the simulator's part): a straight-line map
y' = YFIX + S (y - YFIX) makes the expected estimate exact.
"""

from __future__ import annotations

import math
import signal
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.duration import Duration  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402

from _suite_helpers import child_env, spin_until  # noqa: E402
from hop_ros.interfaces import (APEX_TOPIC, EVENT_QOS, EVENT_TOPIC, PAIRS_TOPIC,  # noqa: E402
                                RETURN_MAP_FIELDS, RETURN_MAP_TOPIC)
from hop_ros.nodes.analysis import AnalysisNode  # noqa: E402
from hop_ros.nodes.common import profile  # noqa: E402

YFIX, SLOPE = 1.08, -0.4
FIRST_MAP = 10  # the pair (1-based) from which event_script() yields an estimate (min_pairs 3)
WAIT = 20.0  # [s] upper bound of every wait (never an assertion on time)


def linear_map(y: float) -> float:
    return YFIX + SLOPE * (y - YFIX)


def event_script(releases=(1.2, 1.085, 1.075, 1.09, 1.07), hops_per_chain=3):
    """(kind, height, stamp_s) events: each release followed by hops of the linear map.

    The first release (1.2) is far from the fixed point, as a suite's initial drop is.
    """
    events, t = [], 0.0
    for release in releases:
        events.append(('release', release, t))
        y = release
        for _ in range(hops_per_chain):
            y = linear_map(y)
            t += 0.5
            events.append(('apex', y, t))
        t += 0.001
    return events


def event_msg(kind: str, height: float, t: float) -> JointState:
    msg = JointState(name=[kind], position=[height])
    msg.header.stamp.sec = int(t)
    msg.header.stamp.nanosec = int(round((t - int(t)) * 1e9))
    return msg


class Observer:
    """A test node that publishes events and collects what the analysis node publishes."""

    def __init__(self, context, name='observer'):
        self.node = rclpy.create_node(name, context=context)
        self.events = self.node.create_publisher(JointState, EVENT_TOPIC, profile(EVENT_QOS))
        self.apex = self.node.create_publisher(Float64, APEX_TOPIC, profile(EVENT_QOS))
        self.pairs: list[list[float]] = []
        self.maps: list[list[float]] = []
        self.node.create_subscription(Float64MultiArray, PAIRS_TOPIC,
                                      lambda m: self.pairs.append(list(m.data)), profile(EVENT_QOS))
        self.node.create_subscription(Float64MultiArray, RETURN_MAP_TOPIC,
                                      lambda m: self.maps.append(list(m.data)), profile(EVENT_QOS))

    def matched(self, with_apex=False) -> bool:
        ok = (self.events.get_subscription_count() >= 1
              and self.node.count_publishers(PAIRS_TOPIC) >= 1
              and self.node.count_publishers(RETURN_MAP_TOPIC) >= 1)
        return ok and (not with_apex or self.apex.get_subscription_count() >= 1)

    def play(self, events, executor) -> None:
        for kind, height, t in events:
            self.events.publish(event_msg(kind, height, t))
            if kind == 'apex':
                self.apex.publish(Float64(data=height))
            executor.spin_once(timeout_sec=0.0)


def expected_pairs(events):
    out, prev = [], None
    for kind, height, _ in events:
        if kind == 'apex' and prev is not None:
            out.append([prev, height])
        prev = height
    return out


def test_pairs_and_return_map(ros_context):
    analysis = AnalysisNode(context=ros_context, parameter_overrides=[
        Parameter('min_pairs', value=3), Parameter('fit_halfwidth', value=0.03)])
    obs = Observer(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(analysis)
    executor.add_node(obs.node)
    try:
        assert spin_until(executor, obs.matched, WAIT)
        events = event_script()
        obs.play(events, executor)
        want = expected_pairs(events)
        n_maps = len(want) - FIRST_MAP + 1
        # A barrier: one more apex, whose pair and map come after any the script caused (each
        # topic has one writer, in order), so what came before them is all there is.
        last = events[-1]
        barrier = ('apex', linear_map(last[1]), last[2] + 0.5)
        obs.play([barrier], executor)
        assert spin_until(executor, lambda: [last[1], barrier[1]] in obs.pairs
                          and any(m[RETURN_MAP_FIELDS.index('n')] == len(want) - 1
                                  for m in obs.maps), WAIT)
        assert obs.pairs[-1] == [last[1], barrier[1]] and len(obs.maps) == n_maps + 1
        obs.pairs.pop()
        obs.maps.pop()
        # Exactly the natural pairs: one per apex, none from an apex to the next release.
        assert len(obs.pairs) == len(want)
        assert np.allclose(obs.pairs, want, rtol=0, atol=1e-15)
        assert len(obs.pairs) == sum(1 for e in events if e[0] == 'apex')
        assert [1.2, linear_map(1.2)] in obs.pairs
        assert not any(p[1] in (1.085, 1.075, 1.09, 1.07) for p in obs.pairs)
        # The estimate appears once 3 perturbed pairs sit inside the window: releases 1.085,
        # 1.075, 1.09 (the 1.2 drop is outside the 0.03 m window) -> from pair FIRST_MAP on.
        assert obs.maps, 'no return map was published'
        final = dict(zip(RETURN_MAP_FIELDS, obs.maps[-1]))
        assert final['S'] == pytest.approx(SLOPE, abs=1e-9)
        assert final['yfix'] == pytest.approx(YFIX, abs=1e-9)
        assert final['S_stderr'] == pytest.approx(0.0, abs=1e-6)
        assert final['r2'] == pytest.approx(1.0, abs=1e-9)
        # The far initial drop (1.2 -> 1.032 -> 1.0992) is left out of the local fit.
        assert final['n'] == len(want) - 2
        assert len(obs.maps) == n_maps
    finally:
        executor.shutdown()
        analysis.destroy_node()
        obs.node.destroy_node()


def test_runtime_parameters_are_validated(ros_context):
    analysis = AnalysisNode(context=ros_context)
    try:
        bad = analysis.set_parameters([Parameter('min_pairs', value=0)])[0]
        assert not bad.successful
        assert not analysis.set_parameters([Parameter('fit_halfwidth', value=-0.1)])[0].successful
        assert not analysis.set_parameters([Parameter('output', value='/tmp/x')])[0].successful
        assert analysis.set_parameters([Parameter('fit_halfwidth', value=0.01)])[0].successful
        assert analysis.get_parameter('fit_halfwidth').value == 0.01
    finally:
        analysis.destroy_node()


@pytest.mark.parametrize('arg, word', [('compression:=foo', 'compression'),
                                       ('min_pairs:=0', 'min_pairs'),
                                       ('fit_halfwidth:=abc', 'fit_halfwidth')])
def test_bad_parameter_is_one_line_exit_2(spawn, arg, word):
    proc = spawn([sys.executable, '-m', 'hop_ros.nodes.analysis', '--ros-args', '-p', arg],
                 name='analysis_bad', env=child_env(spawn.env))
    assert spawn.wait(proc, WAIT) == 2
    out = spawn.output(proc)
    assert 'Traceback' not in out
    assert word in out


def _read_bag(path):
    from mcap.reader import make_reader

    files = sorted(path.glob('*.mcap'))
    assert files, f'no .mcap file in {path}'
    out = []
    for f in files:
        with open(f, 'rb') as fh:
            for _schema, channel, message in make_reader(fh).iter_messages(log_time_order=False):
                out.append((channel.topic, bytes(message.data), message.log_time))
    return out


def test_records_bag_closes_on_sigint_and_replay_agrees(spawn, ros_context, tmp_path):
    bag = tmp_path / 'apexes'
    proc = spawn([sys.executable, '-m', 'hop_ros.nodes.analysis', '--ros-args',
                  '-p', f'output:={bag}', '-p', 'min_pairs:=3', '-p', 'compression:=zstd',
                  '-p', 'fit_halfwidth:=0.03'],
                 name='analysis', env=child_env(spawn.env))
    obs = Observer(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(obs.node)
    events = event_script()
    want = expected_pairs(events)
    try:
        assert spin_until(executor, lambda: obs.matched(with_apex=True) or proc.poll() is not None,
                          WAIT), spawn.output(proc)
        assert proc.poll() is None, spawn.output(proc)
        obs.play(events, executor)
        assert spin_until(executor, lambda: len(obs.pairs) >= len(want)
                          and len(obs.maps) >= len(want) - FIRST_MAP + 1, WAIT), spawn.output(proc)
        live_map = obs.maps[-1]
        # The pairs prove the events arrived; the apexes go by their own writer, which the
        # analysis node may have matched later: stop it only once it holds every sample.
        for pub in (obs.events, obs.apex):
            assert pub.wait_for_all_acked(Duration(seconds=WAIT)), spawn.output(proc)
    finally:
        executor.remove_node(obs.node)
    proc.send_signal(signal.SIGINT)
    assert spawn.wait(proc, WAIT) == 0, spawn.output(proc)
    assert 'Traceback' not in spawn.output(proc)

    # Everything arrived in the bag, in order, and metadata.yaml names both topics.
    recorded = _read_bag(bag)
    # The bag names topics as the graph does (absolute), like the recorder's bags.
    ev = [deserialize_message(d, JointState) for t, d, _ in recorded if t == '/' + EVENT_TOPIC]
    assert [(m.name[0], m.position[0]) for m in ev] == [(k, h) for k, h, _ in events]
    apexes = [deserialize_message(d, Float64).data for t, d, _ in recorded
              if t == '/' + APEX_TOPIC]
    assert apexes == [h for k, h, _ in events if k == 'apex']
    meta = (bag / 'metadata.yaml').read_text()
    assert EVENT_TOPIC in meta and APEX_TOPIC in meta

    # Replay: the recorded bytes, published to a fresh analysis node, give the same estimate.
    # The first observer goes first: its event publisher is durable and would replay its own
    # history into the new analysis node too.
    obs.node.destroy_node()
    replayed = AnalysisNode(context=ros_context, parameter_overrides=[
        Parameter('min_pairs', value=3), Parameter('fit_halfwidth', value=0.03)])
    obs2 = Observer(ros_context, name='observer2')
    executor2 = SingleThreadedExecutor(context=ros_context)
    executor2.add_node(replayed)
    executor2.add_node(obs2.node)
    try:
        assert spin_until(executor2, obs2.matched, WAIT)
        for topic, data, _ in recorded:
            if topic == '/' + EVENT_TOPIC:
                obs2.events.publish(data)
            executor2.spin_once(timeout_sec=0.0)
        assert spin_until(executor2, lambda: len(obs2.pairs) >= len(want)
                          and len(obs2.maps) >= len(want) - FIRST_MAP + 1, WAIT)
        assert obs2.pairs == obs.pairs
        assert obs2.maps[-1] == live_map
        assert all(math.isfinite(v) for v in live_map)
    finally:
        executor2.shutdown()
        executor.shutdown()
        replayed.destroy_node()
        obs2.node.destroy_node()
        obs.node.destroy_node()


def test_a_stop_writes_what_was_delivered_but_not_yet_handled(ros_context, tmp_path):
    """Messages DDS delivered before the stop, with no callback run for them yet (the executor
    never spun here), still reach the bag when the node closes it."""
    bag = tmp_path / 'undelivered'
    analysis = AnalysisNode(context=ros_context, parameter_overrides=[
        Parameter('output', value=str(bag))])
    obs = Observer(ros_context)
    try:
        # The graph is read without spinning the analysis node, so no callback runs for it.
        executor = SingleThreadedExecutor(context=ros_context)
        executor.add_node(obs.node)
        assert spin_until(executor, lambda: obs.events.get_subscription_count() >= 1
                          and obs.apex.get_subscription_count() >= 1, WAIT)
        events = event_script()
        obs.play(events, executor)
        for pub in (obs.events, obs.apex):
            assert pub.wait_for_all_acked(Duration(seconds=WAIT))
        executor.shutdown()
    finally:
        analysis.destroy_node()
        obs.node.destroy_node()
    recorded = _read_bag(bag)
    apexes = [deserialize_message(d, Float64).data for t, d, _ in recorded
              if t == '/' + APEX_TOPIC]
    assert apexes == [h for k, h, _ in events if k == 'apex']
    assert sum(1 for t, _, _ in recorded if t == '/' + EVENT_TOPIC) == len(events)
