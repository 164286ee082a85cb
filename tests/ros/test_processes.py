"""No process of a run outlives its runner: Ctrl-C, SIGTERM or a SIGKILLed runner, every launcher.

The runner's children lead their own process groups and are stopped by signalling the group
(``ros2 run`` forwards nothing to the node it starts); a SIGKILLed runner cannot stop anything,
so its children notice the end-of-file on the pipe it held and stop themselves.
"""

from __future__ import annotations

import os
import signal
import sys
import time

import pytest

pytest.importorskip('rclpy')

from _suite_helpers import RUN_TIMEOUT, child_env, wait_for_text  # noqa: E402
from hop_ros import rosenv  # noqa: E402
from hop_ros.suite.processes import ros2_run_available  # noqa: E402

GONE_WITHIN = 5.0    # [s] the bound the issue sets; a bounded wait, not a measurement
EXPECTED_EXIT = {signal.SIGINT: 130, signal.SIGTERM: 130, signal.SIGKILL: -signal.SIGKILL}


LAUNCHERS = ['python -m', 'composed', 'ros2 run']


def launcher_env(spawn, launcher: str) -> dict[str, str]:
    env = child_env(spawn.env)
    if launcher == 'ros2 run':
        if not ros2_run_available():
            pytest.skip('needs the ros2 command line with hop_ros in the ament index '
                        '(source scripts/setup.sh on a machine with ros2cli)')
    else:
        # The `python -m` launcher even where ros2 exists: hide it from this run.
        env['PATH'] = os.pathsep.join(p for p in env.get('PATH', '').split(os.pathsep)
                                      if not os.path.exists(os.path.join(p, 'ros2')))
    return env


def start_suite(spawn, launcher: str):
    args = ['--hops', '5000', '--timeout', str(RUN_TIMEOUT)]
    if launcher == 'composed':
        args.append('--composed')
    return spawn([sys.executable, '-m', 'hop_ros.suite', *args], name='suite',
                 env=launcher_env(spawn, launcher))


def wait_gone(run: set[int], sig: signal.Signals) -> None:
    deadline = time.monotonic() + GONE_WITHIN
    while any(rosenv.alive(p) for p in run) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = sorted(p for p in run if rosenv.alive(p))
    assert not left, f'still running {GONE_WITHIN} s after {sig.name}: {left}'


# Four nodes (and under `ros2 run` a wrapper each), or the one composed process.
RUN_PROCESSES = {'python -m': 4, 'composed': 1, 'ros2 run': 8}


@pytest.mark.parametrize('launcher', LAUNCHERS)
@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM, signal.SIGKILL],
                         ids=['SIGINT', 'SIGTERM', 'SIGKILL'])
def test_no_process_outlives_its_runner(spawn, tmp_path, launcher, sig):
    runner = start_suite(spawn, launcher)
    # Once the loop steps (the simulator's start gate passed: the actuator and the pattern node
    # are up; the analysis node may still be importing).
    assert wait_for_text(spawn, runner, 'lockstep started', RUN_TIMEOUT), spawn.output(runner)
    assert f', {launcher}' in spawn.output(runner)
    run = rosenv.descendants(runner.pid)
    assert len(run) == RUN_PROCESSES[launcher], run
    segments = {pid: rosenv.participant_segments(pid) for pid in run}
    if sig == signal.SIGKILL:
        # The runner's own participant dies with it: teardown removes what it leaves.
        spawn.killed_files.update(rosenv.held_shm_files(runner.pid))
    os.kill(runner.pid, sig)
    wait_gone(run, sig)
    assert spawn.wait(runner, 60) == EXPECTED_EXIT[sig]
    assert 'Traceback' not in spawn.output(runner)
    # Each node stopped cleanly, releasing its DDS resources: a process forced out (killed,
    # or by its own bound after the runner's death) leaves its participant's segment.
    left = {pid: sorted(s for s in segs if os.path.exists(s)) for pid, segs in segments.items()}
    assert not any(left.values()), (left, spawn.output(runner))


@pytest.mark.parametrize('launcher', ['python -m', 'ros2 run'])
def test_ctrl_c_while_the_nodes_start_is_clean(spawn, launcher):
    """Ctrl-C as soon as the nodes are spawned, while they import (numpy, scipy, rclpy): they
    stop without a KeyboardInterrupt traceback, and none is left."""
    runner = start_suite(spawn, launcher)
    deadline = time.monotonic() + RUN_TIMEOUT
    while (len(run := rosenv.descendants(runner.pid)) < RUN_PROCESSES[launcher]
           and runner.poll() is None and time.monotonic() < deadline):
        time.sleep(0.01)
    assert len(run) == RUN_PROCESSES[launcher], (run, spawn.output(runner))
    os.kill(runner.pid, signal.SIGINT)
    wait_gone(run, signal.SIGINT)
    assert spawn.wait(runner, 60) == EXPECTED_EXIT[signal.SIGINT]
    assert 'Traceback' not in spawn.output(runner), spawn.output(runner)
