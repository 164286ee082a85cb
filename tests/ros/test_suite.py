"""The suite runner end to end: real node processes over real DDS, the live S, Ctrl-C, bad input.

Each test runs ``python -m hop_ros.suite`` as a child in the test's own domain (the runner keeps
a ROS_DOMAIN_ID the user set), bounded by ``--timeout`` and by the spawn fixture's teardown.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import time

import numpy as np
import pytest

pytest.importorskip('rclpy')

from _suite_helpers import child_env, pattern_for  # noqa: E402

TOLERANCE_S = 0.05      # live S vs offline S of the sampled model (issue 3)
CONTROL_PERIOD = 1e-3
RUN_TIMEOUT = 90.0      # [s] the runner's own bound; the wait below is a little longer


def suite_cmd(*args: str) -> list[str]:
    return [sys.executable, '-m', 'hop_ros.suite', *args]


def offline(fl: str, fv: str, pattern_file) -> tuple[float, float]:
    """(yfix, S) of the sampled single-cycle map nearest the pattern's release height."""
    from hop_ros.model.activation import load_pattern
    from hop_ros.model.analysis import nearest_fixed_point

    pattern = load_pattern(pattern_file)
    best = nearest_fixed_point(fl, fv, pattern.genes, pattern.release_height,
                               control_period=CONTROL_PERIOD)
    assert best is not None and best.S != 1.0, f'M[{fl},{fv}] has no isolated fixed point'
    return best.y, best.S


@pytest.mark.parametrize('fl, fv, composed', [('hill', 'hill', False),
                                              ('constant', 'linear', True)])
def test_live_slope_matches_offline_sampled_model(spawn, tmp_path, fl, fv, composed):
    pattern = pattern_for(fl, fv, tmp_path)
    yfix_off, S_off = offline(fl, fv, pattern)
    summary_file = tmp_path / 'summary.json'
    bag = tmp_path / 'apexes'
    args = ['--fl', fl, '--fv', fv, '--pattern', str(pattern), '--hops', '24',
            '--release-height', f'{yfix_off + 0.03:.4f}', '--perturb-every', '3',
            '--perturb-size', '0.005', '--record', str(bag), '--summary-json', str(summary_file),
            '--log-dir', str(tmp_path / 'logs'), '--timeout', str(RUN_TIMEOUT), '-q']
    if composed:
        args.append('--composed')
    proc = spawn(suite_cmd(*args), name='suite', env=child_env(spawn.env))
    assert proc.wait(timeout=RUN_TIMEOUT + 30) == 0, spawn.output(proc)
    summary = json.loads(summary_file.read_text())

    assert summary['status'] == 'done'
    assert summary['domain_id'] == int(spawn.env['ROS_DOMAIN_ID'])
    assert summary['apexes_analysed'] >= 24
    # Every node ended (how cleanly is test_ctrl_c_...'s subject).
    assert all(code is not None for code in summary['exit_codes'].values())
    # With a `ros2` on PATH and hop_ros in the ament index the runner uses `ros2 run`.
    from hop_ros.suite import ros2_run_available
    assert summary['launcher'] == ('composed' if composed else
                                   'ros2 run' if ros2_run_available() else 'python -m')
    # The schedule perturbed around the fixed point, and the analysis fitted those pairs.
    done = [p for p in summary['perturbations'] if p['ok']]
    assert len(done) >= 4
    assert all(abs(p['release_height'] - yfix_off) < 0.01 for p in done)
    assert summary['fixed_point'] == pytest.approx(yfix_off, abs=1e-3)
    assert abs(summary['S'] - S_off) <= TOLERANCE_S, (summary['S'], S_off)
    assert summary['S_stderr'] < TOLERANCE_S
    assert summary['real_time_factor'] > 0

    # The first chain starts at the requested drop; the bag holds every event the runner saw.
    assert summary['events'][0]['kind'] == 'release'
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    from mcap.reader import make_reader

    heights = []
    for f in sorted(bag.glob('*.mcap')):
        with open(f, 'rb') as fh:
            for _s, channel, message in make_reader(fh).iter_messages():
                if channel.topic == 'hopper/apex_event':
                    msg = deserialize_message(bytes(message.data), JointState)
                    heights.append((msg.name[0], msg.position[0]))
    seen = [(e['kind'], e['height']) for e in summary['events']]
    assert heights[:len(seen)] == seen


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
    assert proc.wait(timeout=RUN_TIMEOUT + 30) == 0, spawn.output(proc)
    summary = json.loads(summary_file.read_text())
    assert summary['domain_id'] == ros_domain
    assert summary['apexes_analysed'] >= 2


def test_constants_repeated_for_a_light_import_agree_with_the_model():
    """suite.py repeats LAWS and RELEASE_RANGE (importing hop_ros.model loads numba)."""
    from hop_ros import suite
    from hop_ros.model.activation import RELEASE_RANGE
    from hop_ros.model.muscle import LAWS

    assert suite.LAWS == LAWS
    assert suite.RELEASE_RANGE == RELEASE_RANGE


def _wait_for_text(path, text: str, proc, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if path.exists() and text in path.read_text(errors='replace'):
            return True
        time.sleep(0.1)
    return False


def test_ctrl_c_stops_every_process_and_writes_summary(spawn, tmp_path):
    summary_file = tmp_path / 'summary.json'
    pattern = pattern_for('hill', 'hill', tmp_path)
    proc = spawn(suite_cmd('--pattern', str(pattern), '--hops', '100000', '--summary-json',
                           str(summary_file), '--log-dir', str(tmp_path / 'logs'),
                           '--timeout', str(RUN_TIMEOUT)),
                 name='suite', env=child_env(spawn.env))
    log = tmp_path / '00_suite.log'
    # Interrupt once the loop runs (10 apexes analysed), as a user pressing Ctrl-C would.
    assert _wait_for_text(log, '10/100000 apexes analysed', proc, RUN_TIMEOUT), \
        spawn.output(proc)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(timeout=60) == 130, spawn.output(proc)
    out = spawn.output(proc)
    assert 'Traceback' not in out
    summary = json.loads(summary_file.read_text())
    assert summary['status'] == 'interrupted'
    assert summary['apexes_analysed'] >= 10
    # Every node stopped on the first SIGINT (status 0, no escalation) and is gone.
    assert summary['exit_codes'] == {name: 0 for name in summary['pids']}, summary['exit_codes']
    assert set(summary['pids']) == {'simulator', 'actuator', 'activation_pattern', 'analysis'}
    for pid in summary['pids'].values():
        with pytest.raises(ProcessLookupError):
            os.kill(pid, 0)


@pytest.mark.parametrize('args, word', [
    (['--hops', '0'], '--hops'),
    (['--fl', 'quadratic'], '--fl'),
    (['--perturb-size', '-1'], '--perturb-size'),
    (['--pattern', '/nonexistent/pattern.yaml'], '/nonexistent/pattern.yaml'),
    (['--fl', 'linear', '--pattern', 'PATTERN'], 'expected M[linear,hill]'),
    (['-p', 'nobody.x=1'], 'NODE.NAME=VALUE'),
    (['--summary-json', 'BLOCKED/summary.json'], '--summary-json'),
])
def test_bad_input_is_one_line_and_exit_2(spawn, tmp_path, args, word):
    pattern = pattern_for('hill', 'hill', tmp_path)
    (tmp_path / 'blocked').write_text('a file where a directory is expected')
    args = [str(pattern) if a == 'PATTERN' else
            a.replace('BLOCKED', str(tmp_path / 'blocked')) for a in args]
    proc = spawn(suite_cmd(*args), name='suite_bad', env=child_env(spawn.env))
    assert proc.wait(timeout=60) == 2
    out = spawn.output(proc)
    assert 'Traceback' not in out
    errors = [line for line in out.splitlines() if 'error' in line]
    assert len(errors) == 1 and word in errors[0], out


def test_register_adds_the_suite_subcommand():
    from hop_ros import suite

    parser = argparse.ArgumentParser(prog='hop-ros')
    suite.register(parser.add_subparsers(dest='command'))
    args = parser.parse_args(['suite', '--fl', 'constant', '--fv', 'linear', '--hops', '5',
                              '--composed'])
    assert args.func is suite.run_from_args
    assert (args.fl, args.fv, args.hops, args.composed) == ('constant', 'linear', 5, True)
    assert np.isclose(args.perturb_size, 0.005)
