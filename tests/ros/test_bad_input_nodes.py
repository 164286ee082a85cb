"""Hostile input at the nodes and the suite (issue 9): pattern and parameter files (rows 1, 3,
4) given at startup or, for pattern_file, at runtime over the parameter service; and parameter
overrides a node does not declare (row 5). Real node processes over real DDS, bounded waits."""

from __future__ import annotations

import sys

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from _suite_helpers import child_env  # noqa: E402
from hop_ros.interfaces import (ACTIVATION_STAMPED_TOPIC, COMMAND_QOS, HOPPER_JOINT,  # noqa: E402
                                STATE_QOS, STATE_TOPIC)
from hop_ros.nodes.common import StartupError, profile, time_msg  # noqa: E402
from hop_ros.nodes.simulator import SimulatorNode  # noqa: E402

MESSAGE_LIMIT = 300
BOMB_VALUE = '[' + ', '.join(f'&{k} [{", ".join([f"*{p}"] * 9 if p else ["lol"] * 9)}]'
                             for k, p in zip('abcdefg', ['', *'abcdef'])) + ']'


@pytest.fixture
def bad_files(tmp_path):
    """name -> path of a hostile file: tiny grid step, alias bombs, binary, huge."""
    def pattern(grid_step='0.025', fl='hill'):
        return (f'fl: {fl}\nfv: hill\ngrid_step: {grid_step}\nactivation: [0.0, 0.5, 1.0]\n'
                f'release_height: 1.1\n')
    files = {
        'tiny_grid': pattern('1.0e-20'),
        'bomb_pattern': pattern(fl=BOMB_VALUE),
        'bomb_params': f'params:\n  L0: {BOMB_VALUE}\n',
        'binary': bytes(range(256)) * 4,
        'huge_pattern': pattern() + '#' * 100_000 + '\n',
    }
    paths = {}
    for name, content in files.items():
        path = tmp_path / f'{name}.yaml'
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        paths[name] = path
    return paths


def one_error_line(spawn, proc):
    # spawn.wait: a node still running after 30 s fails the test with its stacks (SIGABRT).
    status = spawn.wait(proc, 30.0)
    out = spawn.output(proc)
    errors = [line for line in out.splitlines() if 'ERROR' in line or 'error' in line]
    assert status == 2, out[-3000:]
    assert 'Traceback' not in out, out[-3000:]
    assert len(errors) == 1 and len(errors[0]) < MESSAGE_LIMIT + 60, out[-3000:]
    return errors[0]


# -- rows 1, 3, 4 at node startup and in the suite ---------------------------------------------

@pytest.mark.parametrize('node, param, file, expected', [
    ('activation_pattern', 'pattern_file', 'tiny_grid',
     ['grid_step=1e-20', 'expected a value in [0.001, 0.1] s']),
    ('activation_pattern', 'pattern_file', 'bomb_pattern', ['alias']),
    ('activation_pattern', 'pattern_file', 'huge_pattern', ['at most 64 KiB']),
    ('activation_pattern', 'params_file', 'binary', ['not a text file']),
    ('activation_pattern', 'params_file', 'bomb_params', ['alias']),
    ('simulator', 'params_file', 'binary', ['not a text file']),
    ('simulator', 'params_file', 'bomb_params', ['alias']),
])
def test_hostile_file_at_startup_is_one_line_exit_2(node_proc, spawn, bad_files, node, param,
                                                    file, expected):
    path = bad_files[file]
    line = one_error_line(spawn, node_proc(node, '-p', f'{param}:={path}'))
    for text in [str(path), *expected]:
        assert text in line, line


@pytest.mark.parametrize('file, expected', [('tiny_grid', 'grid_step=1e-20'),
                                            ('bomb_pattern', 'alias')])
def test_hostile_pattern_for_the_suite_is_one_line_exit_2(spawn, bad_files, file, expected):
    proc = spawn([sys.executable, '-m', 'hop_ros', 'suite', '--pattern', str(bad_files[file]),
                  '--hops', '8'], name='suite_bad', env=child_env(spawn.env))
    assert spawn.wait(proc, 60) == 2
    out = spawn.output(proc)
    lines = [line for line in out.splitlines() if line.strip()]
    assert 'Traceback' not in out and len(lines) == 1, out[-3000:]
    assert expected in lines[0] and len(lines[0]) < MESSAGE_LIMIT, lines[0][:400]


# -- row 3 at runtime: a refused pattern_file never stalls the node ----------------------------

class StateDriver:
    """Plays the simulator's part for an activation_pattern process: states in, values out."""

    def __init__(self, tools, context):
        self.tools = tools
        self.node = rclpy.create_node('state_driver', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.pub = self.node.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
        self.stamps: set[int] = set()
        self.node.create_subscription(JointState, ACTIVATION_STAMPED_TOPIC, self._on_value,
                                      profile(COMMAND_QOS))
        self.k = 0
        self.params = AsyncParameterClient(self.node, 'activation_pattern')

    def _on_value(self, msg):
        self.stamps.add(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)

    def wait_ready(self):
        assert self.tools.spin_until(self.executor, lambda: (
            self.pub.get_subscription_count() >= 1 and self.params.services_are_ready()
            and self.node.count_publishers(ACTIVATION_STAMPED_TOPIC) >= 1))

    def step(self):
        """One state (in flight, 1 ms steps); True once the value for it came back."""
        self.k += 1
        ns = self.k * 1_000_000
        msg = JointState(name=[HOPPER_JOINT], position=[1.1], velocity=[0.0], effort=[0.0])
        msg.header.stamp = time_msg(ns)
        self.pub.publish(msg)
        return self.tools.spin_until(self.executor, lambda: ns in self.stamps)

    def set_pattern_file(self, path):
        future = self.params.set_parameters([Parameter('pattern_file', value=str(path))])
        assert self.tools.spin_until(self.executor, future.done)
        return future.result().results[0]

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()


def test_runtime_pattern_file_is_refused_and_the_node_keeps_answering(
        tools, node_proc, spawn, ros_context, bad_files, pattern_file):
    proc = node_proc('activation_pattern')
    driver = StateDriver(tools, ros_context)
    try:
        driver.wait_ready()
        assert all(driver.step() for _ in range(5))
        for name, expected in (('bomb_pattern', 'alias'), ('tiny_grid', 'grid_step=1e-20'),
                               ('huge_pattern', 'at most 64 KiB'),
                               ('binary', 'not a text file')):
            result = driver.set_pattern_file(bad_files[name])
            assert not result.successful
            assert expected in result.reason and len(result.reason) < MESSAGE_LIMIT, \
                result.reason[:400]
            assert all(driver.step() for _ in range(5)), f'no answers after {name}'
        good = pattern_file('hill', 'hill')
        assert driver.set_pattern_file(good).successful
        assert tools.wait_output(spawn, proc, 'now replaying', executor=driver.executor)
        assert all(driver.step() for _ in range(5))
    finally:
        driver.close()
    assert proc.poll() is None
    assert 'Traceback' not in spawn.output(proc)


# -- row 5: parameter overrides a node did not declare -----------------------------------------

@pytest.mark.parametrize('node, args, expected', [
    ('simulator', ['-p', 'releas_height:=1.3'], ["'releas_height'", "'release_height'"]),
    ('simulator', ['PARAMS', '/**', 'bogus: 3'], ["'bogus'", 'simulator']),
    ('simulator', ['PARAMS', 'simulator', 'releas_height: 1.3'], ["'release_height'"]),
    ('simulator', ['PARAMS', '/simulator', 'max_hop: 3'], ["'max_hops'"]),
    ('actuator', ['-p', 'fl_modle:=hill', '-p', 'Fmx:=2000.0'],
     ["'Fmx' (did you mean 'Fmax'?)", "'fl_modle' (did you mean 'fl_model'?)"]),
    ('activation_pattern', ['-p', 'patern_file:=x.yaml'], ["'pattern_file'"]),
    ('analysis', ['-p', 'min_pair:=3'], ["'min_pairs'"]),
    ('recorder', ['-p', 'output:=BAG', '-p', 'chunk_sise:=4096'], ["'chunk_size'"]),
])
def test_undeclared_parameter_override_is_refused(tools, node_proc, spawn, tmp_path, node, args,
                                                 expected):
    if args[0] == 'PARAMS':
        _, key, entry = args
        params = tmp_path / 'extra.yaml'
        params.write_text(f'{key}:\n  ros__parameters:\n    {entry}\n', encoding='utf-8')
        args = ['--params-file', str(params)]
    args = [a.replace('BAG', str(tmp_path / 'bag')) for a in args]
    # (the recorder has no default parameter file)
    line = one_error_line(spawn, node_proc(node, *args, params_file=node != 'recorder'))
    assert 'not declared by' in line, line
    for text in expected:
        assert text in line, line


def test_overrides_for_other_nodes_are_not_this_nodes_business(tools, node_proc, spawn,
                                                                tmp_path):
    """A shared params file: the entries under another node's name go to that node only."""
    params = tmp_path / 'shared.yaml'
    params.write_text('simulator:\n  ros__parameters:\n    release_height: 1.2\n'
                      'actuator:\n  ros__parameters:\n    fl_model: linear\n', encoding='utf-8')
    proc = node_proc('simulator', '--params-file', str(params))
    assert tools.wait_output(spawn, proc, 'release from 1.2 m')
    assert proc.poll() is None, spawn.output(proc)


def test_parameter_overrides_argument_is_checked_too(ros_context):
    """What a composing runner passes as parameter_overrides= (hop_ros.suite's container)."""
    from hop_ros.nodes.common import check_parameter_overrides

    sim = SimulatorNode(context=ros_context, parameter_overrides=[
        Parameter('release_height', value=1.1), Parameter('bogus', value=3)])
    try:
        with pytest.raises(StartupError, match=r"parameter 'bogus' not declared by simulator"):
            check_parameter_overrides(sim)
    finally:
        sim.destroy_node()
    sim = SimulatorNode(context=ros_context, parameter_overrides=[
        Parameter('release_height', value=1.1), Parameter('use_sim_time', value=False)])
    try:
        check_parameter_overrides(sim)   # declared by us and by rclpy itself: accepted
    finally:
        sim.destroy_node()
