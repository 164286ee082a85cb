"""The suite runner end to end: real node processes over real DDS, as a user runs it.

Each test runs ``python -m hop_ros.suite`` as a child in the test's own domain (the runner keeps
a ROS_DOMAIN_ID the user set), bounded by ``--timeout`` and by the spawn fixture's teardown.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip('rclpy')

from _suite_helpers import (RUN_TIMEOUT, child_env, pattern_for, run_wait,  # noqa: E402
                            wait_for_text)
from hop_ros import rosenv  # noqa: E402
from hop_ros.suite.processes import ros2_run_available  # noqa: E402

TOLERANCE_S = 0.05      # live S vs offline S of the sampled model (issue 3)
CONTROL_PERIOD = 1e-3
RUN_WAIT = run_wait()


def suite_cmd(*args: str) -> list[str]:
    return [sys.executable, '-m', 'hop_ros.suite', *args]


def suite_child(suite, node: str) -> int:
    """The process group of the suite's child that runs ``node`` (``ros2 run hop_ros <node>``
    or ``python -m hop_ros.nodes.<node>``; each child leads a group of its own)."""
    for pid in rosenv.descendants(suite.pid):
        try:
            with open(f'/proc/{pid}/cmdline', 'rb') as fh:
                argv = fh.read().decode(errors='replace').split('\0')
            leader = os.getpgid(pid) == pid
        except OSError:
            continue
        if leader and (node in argv or f'hop_ros.nodes.{node}' in argv):
            return pid
    raise AssertionError(f'no {node} process below the suite (pid {suite.pid})')


def offline(fl: str, fv: str, pattern_file) -> tuple[float, float]:
    """(yfix, S) of the sampled single-cycle map nearest the pattern's release height."""
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.analysis import nearest_fixed_point

    pattern = load_pattern(pattern_file)
    best = nearest_fixed_point(fl, fv, pattern.genes, pattern.release_height,
                               control_period=CONTROL_PERIOD)
    assert best is not None and best.S != 1.0, f'M[{fl},{fv}] has no isolated fixed point'
    return best.y, best.S


def run_suite(spawn, tmp_path, *args: str, name: str = 'suite') -> dict:
    summary_file = tmp_path / f'{name}.json'
    proc = spawn(suite_cmd(*args, '--summary-json', str(summary_file), '--timeout',
                           str(RUN_TIMEOUT), '-q'), name=name, env=child_env(spawn.env))
    assert spawn.wait(proc, RUN_WAIT) == 0, spawn.output(proc) + node_logs(args)
    return json.loads(summary_file.read_text())


def node_logs(args) -> str:
    """The end of each node's log of a run given ``--log-dir``: what a failed run's own
    output (one line) cannot say."""
    if '--log-dir' not in args:
        return ''
    logs = sorted(Path(args[args.index('--log-dir') + 1]).glob('*.log'))
    return ''.join(f'\n--- {log.name}\n' + '\n'.join(log.read_text(errors='replace')
                                                      .splitlines()[-20:]) for log in logs)


def bag_events(bag) -> list[tuple[str, float, float]]:
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from mcap.reader import make_reader

    events = []
    for f in sorted(bag.glob('*.mcap')):
        with open(f, 'rb') as fh:
            for _s, channel, message in make_reader(fh).iter_messages():
                if channel.topic.lstrip('/') == 'hopper/apex_event':
                    msg = deserialize_message(bytes(message.data), JointState)
                    stamp = msg.header.stamp
                    events.append((msg.name[0], msg.position[0],
                                   stamp.sec + stamp.nanosec * 1e-9))
    return events


@pytest.mark.parametrize('fl, fv, composed', [('hill', 'hill', False),
                                              ('constant', 'linear', True)])
def test_live_slope_matches_offline_sampled_model(spawn, tmp_path, fl, fv, composed):
    pattern = pattern_for(fl, fv, tmp_path)
    yfix_off, S_off = offline(fl, fv, pattern)
    bag = tmp_path / 'apexes'
    args = ['--fl', fl, '--fv', fv, '--pattern', str(pattern), '--hops', '24',
            '--release-height', f'{yfix_off + 0.03:.4f}', '--perturb-every', '3',
            '--perturb-size', '0.005', *(['--composed'] if composed else [])]
    summary = run_suite(spawn, tmp_path, *args, '--record', str(bag),
                        '--log-dir', str(tmp_path / 'logs'))

    assert summary['status'] == 'done'
    assert summary['domain_id'] == int(spawn.env['ROS_DOMAIN_ID'])
    # With a `ros2` on PATH and hop_ros in the ament index the runner uses `ros2 run`.
    assert summary['launcher'] == ('composed' if composed else
                                   'ros2 run' if ros2_run_available() else 'python -m')
    # Exactly the requested apexes: the simulator ends the run after the 24th.
    assert summary['apexes_analysed'] == 24
    assert [e['kind'] for e in summary['events']].count('apex') == 24
    assert all(code is not None for code in summary['exit_codes'].values())
    # The first chain starts at the requested drop; every 3 natural apexes the simulator drops
    # the mass near the fixed point, at the step after the apex (summary: reset_steps).
    events = summary['events']
    assert events[0] == {'kind': 'release', 'height': float(f'{yfix_off + 0.03:.4f}'),
                         'sim_time': 0.0}
    releases = [i for i, e in enumerate(events) if e['kind'] == 'release']
    assert len(releases) == 1 + 7 and len(summary['reset_steps']) == 7
    for i, step in zip(releases[1:], summary['reset_steps']):
        assert [e['kind'] for e in events[i - 3:i]] == ['apex'] * 3
        assert step == int(np.floor(events[i - 1]['sim_time'] / CONTROL_PERIOD)) + 1
        assert events[i]['sim_time'] == pytest.approx(step * CONTROL_PERIOD, abs=1e-12)
        assert abs(events[i]['height'] - yfix_off) < 0.01
    assert summary['fixed_point'] == pytest.approx(yfix_off, abs=1e-3)
    assert abs(summary['S'] - S_off) <= TOLERANCE_S, (summary['S'], S_off)
    assert summary['S_stderr'] < TOLERANCE_S
    assert summary['offline']['sampled']['S'] == pytest.approx(S_off, abs=1e-9)
    assert summary['real_time_factor'] > 0 and summary['late_steps'] == 0
    # The analysis node's bag holds every event of the run, in order.
    assert [(k, h) for k, h, _ in bag_events(bag)] == [(e['kind'], e['height'])
                                                        for e in events]
    if not composed:
        # The same command again: perturbed lockstep runs are identical, bit for bit (kind, sim
        # time, height of every event), whatever the processes' timing was.
        again = run_suite(spawn, tmp_path, *args, name='again')
        assert again['events'] == events and again['reset_steps'] == summary['reset_steps']
        assert again['S'] == summary['S']


def test_domain_id_option_is_used(spawn, tmp_path, ros_domain):
    """--domain-id sets the run's domain (for the runner and its nodes), not just the summary."""
    summary_file = tmp_path / 'summary.json'
    env = child_env(spawn.env)
    # Without the option the runner would pick a random id: the summary tells which one ran.
    env.pop('ROS_DOMAIN_ID', None)
    proc = spawn(suite_cmd('--pattern', str(pattern_for('hill', 'hill', tmp_path)), '--hops', '2',
                           '--perturb-every', '0', '--composed', '--domain-id', str(ros_domain),
                           '--summary-json', str(summary_file), '--timeout', str(RUN_TIMEOUT),
                           '-q'),
                 name='suite', env=env)
    assert spawn.wait(proc, RUN_WAIT) == 0, spawn.output(proc)
    summary = json.loads(summary_file.read_text())
    assert summary['domain_id'] == ros_domain
    assert summary['apexes_analysed'] == 2


def test_second_suite_in_the_same_domain_is_refused(spawn, tmp_path):
    """A second run in the domain exits 2 with one line; the first finishes with S, unmixed."""
    env = child_env(spawn.env)
    first_file = tmp_path / 'first.json'
    first = spawn(suite_cmd('--hops', '40', '--summary-json', str(first_file),
                            '--timeout', str(RUN_TIMEOUT)), name='first', env=env)
    assert wait_for_text(spawn, first, '10/40 apexes analysed', RUN_TIMEOUT)
    # The first run is held while the second looks (its actuator stopped: a lockstep simulator
    # waits for the answer), else it could end first: two busy cores took a second runner 12 s
    # to its check, the first run's last 30 hops 11 s.
    actuator = suite_child(first, 'actuator')
    os.killpg(actuator, signal.SIGSTOP)
    try:
        second = spawn(suite_cmd('--hops', '40', '--release-height', '1.2', '-q',
                                 '--timeout', str(RUN_TIMEOUT)), name='second', env=env)
        assert spawn.wait(second, 60) == 2, spawn.output(second)
    finally:
        os.killpg(actuator, signal.SIGCONT)
    out = spawn.output(second)
    errors = [line for line in out.splitlines() if 'error' in line]
    domain = spawn.env['ROS_DOMAIN_ID']
    assert len(errors) == 1 and f'domain {domain}' in errors[0] and 'simulator' in errors[0] \
        and '--domain-id' in errors[0], out
    assert 'Traceback' not in out
    assert spawn.wait(first, RUN_WAIT) == 0, spawn.output(first)
    summary = json.loads(first_file.read_text())
    assert summary['status'] == 'done' and summary['S'] is not None
    assert summary['apexes_analysed'] == 40
    assert 1.2 not in summary['releases']


def test_ctrl_c_stops_every_process_and_writes_summary(spawn, tmp_path):
    summary_file = tmp_path / 'summary.json'
    pattern = pattern_for('hill', 'hill', tmp_path)
    proc = spawn(suite_cmd('--pattern', str(pattern), '--hops', '5000', '--summary-json',
                           str(summary_file), '--log-dir', str(tmp_path / 'logs'),
                           '--timeout', str(RUN_TIMEOUT)),
                 name='suite', env=child_env(spawn.env))
    # Interrupt once the loop runs (10 apexes analysed), as a user pressing Ctrl-C would.
    assert wait_for_text(spawn, proc, '10/5000 apexes analysed', RUN_TIMEOUT), \
        spawn.output(proc)
    proc.send_signal(2)
    assert spawn.wait(proc, 60) == 130, spawn.output(proc)
    out = spawn.output(proc)
    assert 'Traceback' not in out
    summary = json.loads(summary_file.read_text())
    assert summary['status'] == 'interrupted'
    assert summary['apexes_analysed'] >= 10
    # Every node stopped on the first SIGINT (status 0, no escalation).
    assert summary['exit_codes'] == {name: 0 for name in summary['pids']}, summary['exit_codes']
    assert set(summary['pids']) == {'simulator', 'actuator', 'activation_pattern', 'analysis'}


def test_second_ctrl_c_during_a_composed_shutdown_is_no_traceback(spawn, tmp_path):
    """Ctrl-C twice, as an impatient user does: still one clean stop, exit 130, no traceback."""
    summary_file = tmp_path / 'summary.json'
    proc = spawn(suite_cmd('--hops', '5000', '--composed', '--summary-json', str(summary_file),
                           '--timeout', str(RUN_TIMEOUT)), name='suite', env=child_env(spawn.env))
    assert wait_for_text(spawn, proc, '10/5000 apexes analysed', RUN_TIMEOUT), \
        spawn.output(proc)
    # Both arrive while the runner stops the container (the first starts that stop).
    proc.send_signal(2)
    proc.send_signal(2)
    assert spawn.wait(proc, 60) == 130, spawn.output(proc)
    assert 'Traceback' not in spawn.output(proc)
    assert json.loads(summary_file.read_text())['status'] == 'interrupted'


@pytest.mark.serial
def test_realtime_run_reports_its_deadlines(spawn, tmp_path):
    """Realtime, separate processes: the run ends with S and the loop's deadline accounting."""
    summary = run_suite(spawn, tmp_path, '--mode', 'realtime', '--hops', '24',
                        '--perturb-every', '3', '--log-dir', str(tmp_path / 'logs'))
    assert summary['status'] == 'done' and summary['S'] is not None
    assert summary['apexes_analysed'] == 24
    assert summary['steps'] == round(summary['sim_time'] / CONTROL_PERIOD) > 10_000
    assert 0 <= summary['held_steps'] <= summary['late_steps'] <= summary['steps']
    assert summary['max_late_s'] >= 0.0 and summary['slipped_s'] >= 0.0
    assert summary['parameters']['simulator']['max_wait'] == 0.005
    latency = summary['reply_latency_s']
    assert 0 < latency['p50'] <= latency['p99'] <= latency['max']
    # Late answers are held, not lost: the estimate still belongs to this model.
    assert abs(summary['S'] - summary['offline']['sampled']['S']) < 0.15


STARTED = 'apexes analysed'


@pytest.mark.parametrize('args, word', [
    (['--hops', '0'], '--hops'),
    (['--hops', '6000'], '--hops'),
    (['--fl', 'quadratic'], '--fl'),
    (['--perturb-size', '-1'], '--perturb-size'),
    (['--pattern', '/nonexistent/pattern.yaml'], '/nonexistent/pattern.yaml'),
    (['--fl', 'linear', '--pattern', 'PATTERN'], 'expected M[linear,hill]'),
    (['-p', 'nobody.x=1'], 'NODE.NAME=VALUE'),
    (['-p', 'simulator.release_height=abc'], "'abc'"),
    (['-p', 'simulator.release_height=0.5'], 'release_height'),
    (['-p', 'simulator.L0=1.3', '-p', 'simulator.release_height=1.2'], 'L0 = 1.3'),
    (['-p', 'simulator.releas_height=1.3'], "did you mean 'release_height'"),
    (['-p', 'actuator.fl_model=bogus'], 'constant, linear, hill'),
    (['--summary-json', 'BLOCKED/summary.json'], '--summary-json'),
    (['--summary-json', '/proc/hop_ros.json'], '--summary-json /proc/hop_ros.json'),
    (['--record', 'BLOCKED'], '--record'),
    (['--record', '/proc/hop_ros_bag'], '--record /proc/hop_ros_bag'),
    (['--namespace', '9lives'], '--namespace'),
])
def test_bad_input_is_one_line_and_exit_2_before_anything_starts(spawn, tmp_path, args, word):
    pattern = pattern_for('hill', 'hill', tmp_path)
    (tmp_path / 'blocked').write_text('a file where a directory is expected')
    args = [str(pattern) if a == 'PATTERN' else
            a.replace('BLOCKED', str(tmp_path / 'blocked')) for a in args]
    logs = tmp_path / 'logs'
    proc = spawn(suite_cmd(*args, '--log-dir', str(logs)), name='suite_bad',
                 env=child_env(spawn.env))
    assert spawn.wait(proc, 60) == 2
    out = spawn.output(proc)
    assert 'Traceback' not in out
    errors = [line for line in out.splitlines() if 'error' in line]
    assert len(errors) == 1 and word in errors[0], out
    # Refused before any node started: no node ever wrote a log, no run began.
    assert not (logs.exists() and any(logs.iterdir())) and STARTED not in out


def test_register_adds_the_suite_subcommand():
    from hop_ros import suite

    parser = argparse.ArgumentParser(prog='hop-ros')
    suite.register(parser.add_subparsers(dest='command'))
    args = parser.parse_args(['suite', '--fl', 'constant', '--fv', 'linear', '--hops', '5',
                              '--composed'])
    assert args.func is suite.run_from_args
    assert (args.fl, args.fv, args.hops, args.composed) == ('constant', 'linear', 5, True)
    assert np.isclose(args.perturb_size, 0.005)

