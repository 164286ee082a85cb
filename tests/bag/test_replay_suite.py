"""A full-speed lockstep suite run (with its visualizer), recorded with zero loss beside it,
replayed into ``analysis`` alone.

Needs the other nodes of the project (``hop_ros.suite`` and ``hop_ros.nodes.analysis``);
skipped with the reason when they are not there.
"""

from __future__ import annotations

import importlib.util
import json
import sys

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from _waiting import wait_for  # noqa: E402
from hop_ros.bag.reader import read_bag  # noqa: E402

MISSING = [m for m in ('hop_ros.suite', 'hop_ros.nodes.analysis')
           if importlib.util.find_spec(m) is None]
pytestmark = pytest.mark.skipif(bool(MISSING), reason=f'needs {", ".join(MISSING)}')
SUITE_ARGS = ['--hops', '16', '--perturb-every', '2', '--min-pairs', '2',
              '--fit-halfwidth', '0.01', '--mode', 'lockstep', '--visualize']


def _published(bag, topic):
    """The topic's messages in the order they were published (the writer's send time, which the
    recorder keeps as publish time): a sample a late-matched reader got by repair is received,
    so logged, after newer ones (docs/bags.md)."""
    return sorted(read_bag(bag, topics=[topic]), key=lambda m: m.publish_time_ns)


def _stamps(bag, topic):
    out = []
    for m in _published(bag, topic):
        d = m.decode()
        t = d.clock if topic == '/clock' else d.header.stamp
        out.append(t.sec * 10**9 + t.nanosec)
    return np.array(out)


def test_suite_run_recorded_without_loss_and_replayed_into_analysis(spawn, child_env,
                                                                   ros_domain, ros_context,
                                                                   tmp_path):
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64MultiArray

    from hop_ros.interfaces import EVENT_QOS, RETURN_MAP_TOPIC
    from hop_ros.nodes.common import profile
    bag = tmp_path / 'run'
    rec = spawn([sys.executable, '-m', 'hop_ros.nodes.recorder', '-o', str(bag)],
                name='recorder', env=child_env)
    summary_file = tmp_path / 'summary.json'
    suite = spawn([sys.executable, '-m', 'hop_ros.suite', *SUITE_ARGS, '--domain-id',
                   str(ros_domain), '--summary-json', str(summary_file), '-q',
                   '--timeout', '100'], name='suite', env=child_env)
    assert spawn.wait(suite, 120) == 0, spawn.output(suite)
    rec.send_signal(2)
    assert spawn.wait(rec, 20) == 0, spawn.output(rec)
    summary = json.loads(summary_file.read_text())
    assert summary['S'] is not None, summary['status']
    period = int(round(summary['parameters']['simulator']['control_period'] * 1e9))

    # Zero loss: every lockstep step's state and clock since the recorder matched, and every
    # apex event of the run.
    for topic in ('/hopper/state', '/clock'):
        stamps = _stamps(bag, topic)
        steps = np.diff(stamps)
        # The run does not wait for a recorder started beside it, which may match the state
        # writer after the first steps; from its first message on, no gap anywhere (a reset
        # may repeat a stamp, it never skips one).
        gaps = [(float(stamps[i]) / 1e9, int(steps[i] // period) - 1) for i in np.flatnonzero(
            (steps < 0) | (steps > period))]
        assert len(stamps) > 1000 and not gaps, \
            f'{topic}: {len(stamps)} recorded; (stamp [s] before a gap, steps missing): {gaps}'
    # A recorder started beside the run holds every event the run published, exactly once and
    # in order: the events are durable and the recorder subscribes as the publisher offers.
    events = [m.decode() for m in _published(bag, '/hopper/apex_event')]
    recorded = [(e.name[0], e.position[0], e.header.stamp.sec + e.header.stamp.nanosec * 1e-9)
                for e in events]
    observed = [(e['kind'], e['height'], e['sim_time']) for e in summary['events']]
    assert recorded == observed
    assert observed[0][0] == 'release' and observed[0][2] == 0.0
    pairs = [list(m.decode().data) for m in _published(bag, '/analysis/pairs')]
    assert pairs == summary['pairs'] and len(pairs) == summary['hops_requested']
    # --visualize: what a 3D panel draws is in the bag too (markers in frame ground, the
    # hopper's prismatic joint through stance and flight).
    markers = [m.decode() for m in read_bag(bag, topics=['/hopper/markers'])]
    joints = [m.decode() for m in read_bag(bag, topics=['/joint_states'])]
    assert markers and joints and 'visualizer' in summary['pids']
    assert all(m.header.frame_id == 'ground' for a in markers for m in a.markers)
    assert {tuple(j.name) for j in joints} == {('hopper',)}
    heights = [j.position[0] for j in joints]
    assert min(heights) < 1.0 < max(heights)
    live = [list(m.decode().data) for m in _published(bag, '/analysis/return_map')]
    assert live and live[-1][1] == summary['S']

    # Replay the apex events alone into a fresh analysis node: the same estimates, exactly.
    params = summary['parameters']['analysis']
    analysis = spawn([sys.executable, '-m', 'hop_ros.nodes.analysis', '--ros-args',
                      '-p', f'min_pairs:={params["min_pairs"]}',
                      '-p', f'fit_halfwidth:={float(params["fit_halfwidth"])}'],
                     name='analysis', env=child_env)
    node = rclpy.create_node('replay_probe', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    replayed = []
    node.create_subscription(Float64MultiArray, RETURN_MAP_TOPIC,
                             lambda m: replayed.append(list(m.data)), profile(EVENT_QOS))
    assert wait_for(lambda: node.count_publishers(RETURN_MAP_TOPIC) >= 1, 20, spin=executor)
    # In publish order: an event the recorder got by repair is logged after newer ones.
    player = spawn([sys.executable, '-m', 'hop_ros.nodes.player', str(bag), '--topics',
                    '/hopper/apex_event', '--rate', '5', '--message-order', 'sent',
                    '--wait-for-subscribers', '1'], name='player', env=child_env)
    assert wait_for(lambda: len(replayed) >= len(live) or analysis.poll() is not None,
                    60, spin=executor), spawn.output(analysis) + spawn.output(player)
    assert spawn.wait(player, 30) == 0, spawn.output(player)
    assert replayed == live
    executor.shutdown()
    node.destroy_node()
