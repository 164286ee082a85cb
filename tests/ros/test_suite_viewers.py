"""The suite with a live viewer and another trigger.

``--foxglove PORT`` serves the run to a WebSocket client speaking Foxglove's protocol;
``--trigger touchdown`` times the pattern from each touch-down, and the live S still equals the
offline one for that timing. (A recorder beside ``--visualize``: tests/bag/test_replay_suite.py.)
"""

from __future__ import annotations

import json
import socket
import sys

import pytest

pytest.importorskip('rclpy')

from _foxglove_client import FoxgloveClient  # noqa: E402
from _suite_helpers import RUN_TIMEOUT, child_env, run_wait, wait_for_text  # noqa: E402
from hop_ros.interfaces import EVENT_TOPIC  # noqa: E402

RUN_WAIT = run_wait()


def suite(*args: str) -> list[str]:
    return [sys.executable, '-m', 'hop_ros.suite', *args, '--timeout', str(RUN_TIMEOUT)]


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(('127.0.0.1', 0))
        return sock.getsockname()[1]


def test_foxglove_option_serves_the_run(spawn, tmp_path):
    port = free_port()
    run = spawn(suite('--hops', '20', '--foxglove', str(port)), name='suite',
                env=child_env(spawn.env))
    client = FoxgloveClient.connect(f'ws://127.0.0.1:{port}', timeout=60.0)
    try:
        topic = '/' + EVENT_TOPIC
        assert client.wait_for(lambda: client.topic_channel(topic), 60.0), client.channels
        client.subscribe(topic)
        # The events are durable: the bridge replays them to a client that joins late.
        assert client.wait_for(lambda: len(client.of(topic)) >= 2, 60.0)
    finally:
        client.close()
    assert wait_for_text(spawn, run, 'apexes analysed', RUN_TIMEOUT)
    assert spawn.wait(run, RUN_WAIT) == 0, spawn.output(run)


def test_touchdown_trigger_live_slope_matches_offline(spawn, tmp_path):
    summary_file = tmp_path / 'summary.json'
    run = spawn(suite('--hops', '24', '--perturb-every', '3', '--trigger', 'touchdown',
                      '--composed', '--summary-json', str(summary_file), '-q'),
                name='suite', env=child_env(spawn.env))
    assert spawn.wait(run, RUN_WAIT) == 0, spawn.output(run)
    summary = json.loads(summary_file.read_text())
    assert summary['trigger'] == 'touchdown'
    assert summary['parameters']['activation_pattern']['trigger'] == 'touchdown'
    offline = summary['offline']['sampled']
    assert summary['S'] is not None and abs(summary['S'] - offline['S']) <= 0.05, \
        (summary['S'], offline)
    assert summary['fixed_point'] == pytest.approx(offline['fixed_point'], abs=1e-3)
