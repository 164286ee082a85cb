"""The nodes driven through the real ROS 2 command line, the way a ROS user drives them.

``ros2 run hop_ros <node>``, ``ros2 pkg``, ``ros2 interface``, ``ros2 param``, ``ros2 topic
echo``, ``ros2 service call`` and ``hop-ros suite`` with its ``ros2 run`` launcher. Every test
skips when ``ros2`` is not on PATH (a checkout without ROS 2); with it, hop_ros must be in the
ament index (after ``source scripts/setup.sh``, or a sourced colcon install). Each test has its
own domain; every command runs in its own process group and is stopped by signalling the group,
as Ctrl-C in a terminal does (``ros2 run`` forwards nothing); introspection verbs get
``--no-daemon``, and a test fails if any process it started (a daemon included) outlives it.
"""

from __future__ import annotations

import glob
import json
import math
import os
import re
import shutil
import signal
import subprocess
import time
import uuid

import pytest

pytestmark = pytest.mark.skipif(shutil.which('ros2') is None,
                                reason='ros2 (the ROS 2 command line) is not on PATH')
pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from _suite_helpers import run_wait, spin_until  # noqa: E402
from hop_ros import rosenv  # noqa: E402
from hop_ros.interfaces import (ACTIVATION_STAMPED_TOPIC, APEX_TOPIC, COMMAND_QOS,  # noqa: E402
                                EVENT_QOS, EVENT_TOPIC, FORCE_TOPIC, HOPPER_JOINT,
                                RELEASE_EVENT, RESET_SERVICE, RESET_SERVICE_TYPE, STATE_QOS,
                                STATE_TOPIC)
from hop_ros.nodes.common import profile, stamp_ns  # noqa: E402
from test_packaging import node_executables  # noqa: E402

WAIT = 60.0          # [s] bound of any wait on a condition (start-up, discovery, a message)
STOP_WAIT = 30.0     # [s] from Ctrl-C to the exit of ros2 run and its node
MARKER = 'HOP_ROS_TEST_RUN'  # in the environment of everything a test starts (orphan check)

# node: (arguments after `ros2 run hop_ros <node>`, text of its ready line). A node not listed
# here (a new one in setup.py's NODES) is started without arguments and is up at its first
# log line; add it here if it needs more.
NODE_START = {
    'simulator': ((), 'waiting for'),
    'actuator': ((), 'actuator ready'),
    'activation_pattern': ((), 'replaying'),
    'analysis': ((), '[analysis]: ready'),
    'recorder': (('--ros-args', '-p', 'output:=bag'), 'recording into'),
    # The player logs nothing until it has finished: it is up once a subscriber gets its data.
    'player': (('bag', '--loop'), None),
}


# --- processes ---------------------------------------------------------------------------------

def marked_processes(marker: str) -> list[str]:
    """Live processes whose environment carries ``MARKER=marker``, as 'pid cmdline'."""
    needle = f'{MARKER}={marker}'.encode()
    found = []
    for path in glob.glob('/proc/[0-9]*/environ'):
        pid = int(path.split('/')[2])
        try:
            with open(path, 'rb') as fh:
                if needle not in fh.read().split(b'\0'):
                    continue
            with open(f'/proc/{pid}/cmdline', 'rb') as fh:
                cmdline = fh.read().replace(b'\0', b' ').decode(errors='replace').strip()
        except OSError:
            continue
        if rosenv.alive(pid):
            found.append(f'{pid} {cmdline}')
    return found


def live_group_members(pgid: int) -> list[int]:
    return [pid for pid in rosenv.group_members(pgid) if rosenv.alive(pid)]


class Cli:
    """Runs commands in the test's domain, each in its own process group, all stopped at the end."""

    def __init__(self, spawn, tmp_path) -> None:
        self.spawn = spawn
        self.cwd = tmp_path
        self.marker = uuid.uuid4().hex
        self.env = dict(spawn.env)
        self.env[MARKER] = self.marker

    def start(self, *cmd: str, name: str | None = None) -> subprocess.Popen:
        label = name or '_'.join(c for c in cmd[:4] if not c.startswith('-')).replace('/', '_')
        return self.spawn(list(cmd), name=label, env=self.env, cwd=self.cwd)

    def run(self, *cmd: str, timeout: float = WAIT) -> tuple[int, str]:
        """Run a command to its end (bounded); returns (exit status, stdout + stderr)."""
        proc = self.start(*cmd)
        return self.spawn.wait(proc, timeout), self.spawn.output(proc)

    def output(self, proc: subprocess.Popen) -> str:
        return self.spawn.output(proc)

    def wait_output(self, proc: subprocess.Popen, text: str, executor=None) -> bool:
        """Until ``text`` is in the output of ``proc`` (spinning ``executor`` meanwhile)."""
        deadline = time.monotonic() + WAIT
        while text not in self.output(proc):
            if proc.poll() is not None or time.monotonic() > deadline:
                return text in self.output(proc)
            if executor is not None:
                executor.spin_once(timeout_sec=0.05)
            else:
                time.sleep(0.05)
        return True

    def ctrl_c(self, proc: subprocess.Popen) -> int | None:
        """SIGINT to the process group of ``proc`` (what Ctrl-C does); its exit status."""
        os.killpg(proc.pid, signal.SIGINT)
        try:
            return proc.wait(STOP_WAIT)
        except subprocess.TimeoutExpired:
            return None


@pytest.fixture
def cli(spawn, tmp_path):
    cli = Cli(spawn, tmp_path)
    yield cli
    spawn.stop_all()
    # Nothing the test started outlives it: no node that ros2 run left behind, no ROS 2 daemon.
    deadline = time.monotonic() + 5.0
    while marked_processes(cli.marker) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = marked_processes(cli.marker)
    for entry in left:
        try:
            os.kill(int(entry.split()[0]), signal.SIGKILL)
        except ProcessLookupError:
            pass
    assert not left, f'processes outlived the test: {left}'


@pytest.fixture
def graph(ros_context):
    """A node and executor of the test's own in its domain (publishers, subscriptions)."""
    node = Node('ros2cli_test', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.remove_node(node)
        node.destroy_node()


def assert_clean_exit(cli: Cli, proc: subprocess.Popen, what: str) -> None:
    code = cli.ctrl_c(proc)
    text = cli.output(proc)
    assert code == 0, f'{what}: exit status {code} after Ctrl-C:\n{text}'
    assert not live_group_members(proc.pid), f'{what}: its process group outlived ros2 run'
    assert 'Traceback' not in text, text
    assert '[ros2run]' not in text, text   # ros2 run's own line for a node that failed


# --- the package in the ament index ------------------------------------------------------------

def test_hop_ros_is_a_package_of_the_ros2_cli(cli):
    code, out = cli.run('ros2', 'pkg', 'executables', 'hop_ros')
    assert code == 0, (f'hop_ros is not in the ament index (AMENT_PREFIX_PATH='
                       f'{cli.env.get("AMENT_PREFIX_PATH")!r}): source scripts/setup.sh or a '
                       f'colcon install\n{out}')
    listed = {line.split()[1] for line in out.splitlines() if line.startswith('hop_ros ')}
    assert set(node_executables()) <= listed, out

    code, out = cli.run('ros2', 'pkg', 'xml', 'hop_ros', '--tag', 'license')
    assert code == 0 and out.split() == ['Apache-2.0'], out
    code, prefix = cli.run('ros2', 'pkg', 'prefix', '--share', 'hop_ros')
    assert code == 0, prefix
    share = prefix.strip()
    for path in ('package.xml', 'config/actuator.yaml', 'config/patterns/hill_hill.yaml',
                 'msg_docs/hopper_state.md'):
        assert os.path.isfile(os.path.join(share, path)), path

    # The wheels' message packages are in the same index.
    code, out = cli.run('ros2', 'interface', 'show', 'sensor_msgs/msg/JointState')
    assert code == 0 and 'float64[] effort' in out, out
    code, out = cli.run('ros2', 'interface', 'show', 'std_srvs/srv/Trigger')
    assert code == 0 and 'bool success' in out, out


# --- every node through ros2 run ---------------------------------------------------------------

def write_bag(path) -> None:
    """A bag with a few hopper/apex messages (for the player)."""
    from rclpy.serialization import serialize_message

    from hop_ros.bag.metadata import qos_dict
    from hop_ros.interfaces import EVENT_QOS
    from hop_ros.bag.writer import BagWriter

    t0 = 1_700_000_000_000_000_000
    with BagWriter(path) as writer:
        writer.add_topic('/' + APEX_TOPIC, 'std_msgs/msg/Float64', [qos_dict(EVENT_QOS)])
        for i in range(20):
            writer.write('/' + APEX_TOPIC, serialize_message(Float64(data=1.0 + i / 100)),
                         t0 + i * 10_000_000)


@pytest.mark.parametrize('node', node_executables())
def test_node_started_by_ros2_run_is_ready_and_exits_0_on_ctrl_c(node, cli, graph, tmp_path):
    args, ready = NODE_START.get(node, ((), f'[{node}]:'))
    ros_node, executor = graph
    received = []
    if node == 'player':
        write_bag(tmp_path / 'bag')
        ros_node.create_subscription(Float64, APEX_TOPIC, received.append, 10)
    proc = cli.start('ros2', 'run', 'hop_ros', node, *args)
    if ready is None:
        up = spin_until(executor, lambda: received or proc.poll() is not None, WAIT)
        up = up and bool(received)
    else:
        up = cli.wait_output(proc, ready)
    assert up and proc.poll() is None, f'{node} is not up:\n{cli.output(proc)}'
    assert_clean_exit(cli, proc, f'ros2 run hop_ros {node}')


# --- parameters ------------------------------------------------------------------------------

class StateProbe:
    """Publishes single states to the actuator and collects its force answers by stamp."""

    def __init__(self, node: Node, executor) -> None:
        self.executor = executor
        self.forces: dict[int, tuple[float, float]] = {}
        self.pub = node.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
        self.sub = node.create_subscription(JointState, FORCE_TOPIC, self._on_force,
                                            profile(COMMAND_QOS))

    def _on_force(self, msg: JointState) -> None:
        self.forces[stamp_ns(msg.header.stamp)] = (msg.position[0], msg.effort[0])

    def matched(self) -> bool:
        return spin_until(self.executor, lambda: self.pub.get_subscription_count() >= 1
                          and self.sub.get_publisher_count() >= 1, WAIT)

    def force(self, step: int, y: float, v: float) -> tuple[float, float]:
        """(activation used, force) of the answer to the state (y, v) stamped step ms."""
        msg = JointState(name=[HOPPER_JOINT], position=[y], velocity=[v], effort=[0.0])
        ns = step * 1_000_000
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)
        self.pub.publish(msg)
        assert spin_until(self.executor, lambda: ns in self.forces, WAIT), \
            f'no {FORCE_TOPIC} answer to the state stamped {ns} ns'
        return self.forces[ns]


def test_actuator_fl_model_set_through_ros2_param(cli, graph):
    from hop_ros.model.muscle import MuscleLaw
    from hop_ros.model.params import load_params

    node, executor = graph
    probe = StateProbe(node, executor)
    a, y, v = 0.5, 0.95, -0.8
    proc = cli.start('ros2', 'run', 'hop_ros', 'actuator', '--ros-args',
                     '-p', f'initial_activation:={a}', '-p', 'activation_source:=latest')
    assert cli.wait_output(proc, 'actuator ready'), cli.output(proc)
    assert probe.matched(), 'the actuator never matched our state publisher'
    hill = MuscleLaw('hill', 'hill', load_params()).force(a, y, v)
    linear = MuscleLaw('linear', 'hill', load_params()).force(a, y, v)
    assert abs(linear - hill) > 1.0   # the two laws differ at this state
    used, force = probe.force(1, y, v)
    assert used == a and force == pytest.approx(hill, rel=1e-12)

    code, out = cli.run('ros2', 'param', 'set', '--no-daemon', '--timeout', str(int(WAIT)),
                        '/actuator', 'fl_model', 'bogus')
    assert 'Setting parameter failed' in out and 'bogus' in out, out
    assert all(choice in out for choice in ('constant', 'linear', 'hill')), out
    code, out = cli.run('ros2', 'param', 'get', '--no-daemon', '--timeout', str(int(WAIT)),
                        '/actuator', 'fl_model')
    assert code == 0 and out.strip().endswith('hill'), out
    assert probe.force(2, y, v)[1] == pytest.approx(hill, rel=1e-12)

    code, out = cli.run('ros2', 'param', 'set', '--no-daemon', '--timeout', str(int(WAIT)),
                        '/actuator', 'fl_model', 'linear')
    assert code == 0 and 'Set parameter successful' in out, out
    # The very next state is answered with the new law.
    assert probe.force(3, y, v)[1] == pytest.approx(linear, rel=1e-12)
    assert_clean_exit(cli, proc, 'ros2 run hop_ros actuator')


# --- a running loop -----------------------------------------------------------------------------

class EventLog:
    """hopper/apex_event as (kind, height, stamp ns), in arrival order."""

    def __init__(self, node: Node) -> None:
        self.events: list[tuple[str, float, int]] = []
        self.apexes: list[float] = []
        node.create_subscription(JointState, EVENT_TOPIC, self._on_event, profile(EVENT_QOS))
        node.create_subscription(Float64, APEX_TOPIC, lambda m: self.apexes.append(m.data),
                                 profile(EVENT_QOS))

    def _on_event(self, msg: JointState) -> None:
        self.events.append((msg.name[0], msg.position[0], stamp_ns(msg.header.stamp)))


def start_loop(cli: Cli, node: Node, executor) -> dict[str, subprocess.Popen]:
    """simulator, actuator and activation_pattern by ros2 run with their installed config files,
    hopping (the first apex seen); returns their processes."""
    code, share = cli.run('ros2', 'pkg', 'prefix', '--share', 'hop_ros')
    assert code == 0, share
    config = os.path.join(share.strip(), 'config')
    procs = {}
    apexes = []
    node.create_subscription(Float64, APEX_TOPIC, apexes.append, profile(EVENT_QOS))

    def start(name):
        procs[name] = cli.start('ros2', 'run', 'hop_ros', name, '--ros-args', '--params-file',
                                os.path.join(config, f'{name}.yaml'))

    # The muscle first: the simulator starts stepping as soon as an actuator listens, and an
    # actuator that has not matched the pattern's activation yet would answer with none.
    start('actuator')
    start('activation_pattern')
    stamped = node.resolve_topic_name(ACTIVATION_STAMPED_TOPIC)
    assert spin_until(executor, lambda: node.get_publishers_info_by_topic(stamped)
                      and node.get_subscriptions_info_by_topic(stamped), WAIT), \
        '\n'.join(cli.output(p) for p in procs.values())
    start('simulator')
    assert spin_until(executor, lambda: apexes, WAIT), \
        '\n'.join(cli.output(p) for p in procs.values())
    return procs


def test_running_loop_through_param_describe_and_topic_echo(cli, graph):
    node, executor = graph
    log = EventLog(node)
    procs = start_loop(cli, node, executor)

    code, out = cli.run('ros2', 'param', 'describe', '--no-daemon', '--timeout', str(int(WAIT)),
                        '/simulator', 'control_period')
    assert code == 0, out
    assert 'Read only: true' in out, out
    assert re.search(r'Min value: 1e-05\b', out) and re.search(r'Max value: 0\.1\b', out), out

    # The first apex the command line prints is one the simulator published.
    code, out = cli.run('ros2', 'topic', 'echo', '--once', '--no-daemon', '/' + APEX_TOPIC,
                        'std_msgs/msg/Float64')
    match = re.search(r'^data: (\S+)$', out, re.MULTILINE)
    assert code == 0 and match, out
    echoed = float(match.group(1))
    assert spin_until(executor, lambda: echoed in log.apexes, WAIT), (echoed, log.apexes)
    assert 1.0 < echoed < 1.5

    for name, proc in procs.items():
        assert_clean_exit(cli, proc, f'ros2 run hop_ros {name}')


def _rclpy_init_is_a_context_manager() -> bool:
    import rclpy
    return hasattr(rclpy, 'InitContextManager')


# ros2cli 0.36 (Kilted's) runs `with rclpy.init():` in `ros2 service call`; Jazzy's rclpy 7.1
# returns None there (TypeError). A Jazzy install has its own ros2cli, which does not.
@pytest.mark.skipif(not _rclpy_init_is_a_context_manager(),
                    reason="this ros2cli's `ros2 service call` needs `with rclpy.init()`, which "
                           "this rclpy (Jazzy's) does not support")
def test_running_loop_reset_through_ros2_service_call_moves_the_next_release(cli, graph):
    node, executor = graph
    log = EventLog(node)
    procs = start_loop(cli, node, executor)

    # A reset through the service drops the mass from the release_height just set.
    code, out = cli.run('ros2', 'param', 'set', '--no-daemon', '--timeout', str(int(WAIT)),
                        '/simulator', 'release_height', '1.15')
    assert code == 0 and 'Set parameter successful' in out, out
    assert spin_until(executor, lambda: log.events, WAIT)
    before = max(stamp for _, _, stamp in log.events)
    code, out = cli.run('ros2', 'service', 'call', '/' + RESET_SERVICE, RESET_SERVICE_TYPE)
    assert code == 0 and 'success=True' in out, out

    def released():
        return [e for e in log.events if e[0] == RELEASE_EVENT and e[2] > before]
    assert spin_until(executor, released, WAIT), log.events
    kind, height, stamp = released()[0]
    assert height == 1.15
    # ... and the loop hops on from there.
    assert spin_until(executor, lambda: any(e[0] != RELEASE_EVENT and e[2] > stamp
                                            for e in log.events), WAIT), log.events

    for name, proc in procs.items():
        assert_clean_exit(cli, proc, f'ros2 run hop_ros {name}')


# --- the suite with the ros2 run launcher --------------------------------------------------------

def test_suite_with_ros2_on_path_runs_its_nodes_by_ros2_run_and_finishes_with_S(cli, tmp_path):
    summary_file = tmp_path / 'summary.json'
    timeout = 240
    proc = cli.start('hop-ros', 'suite', '--hops', '12', '--perturb-every', '3',
                     '--summary-json', str(summary_file), '--log-dir', str(tmp_path / 'logs'),
                     '--timeout', str(timeout), '-q', name='suite')
    assert cli.spawn.wait(proc, run_wait(timeout)) == 0, cli.output(proc)
    summary = json.loads(summary_file.read_text())
    assert summary['launcher'] == 'ros2 run'
    assert summary['status'] == 'done', summary.get('reason')
    assert summary['apexes_analysed'] >= 12
    assert math.isfinite(summary['S']) and abs(summary['S']) < 1, summary['S']
    assert all(code == 0 for code in summary['exit_codes'].values()), summary['exit_codes']
