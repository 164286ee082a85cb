"""Bad input and failures: startup errors, invalid activations, refused parameter changes, a
killed actuator, and the realtime mode. Real node processes / real DDS, bounded waits."""

from __future__ import annotations

import math
import time

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.parameter_client import AsyncParameterClient  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from hop_ros.model.muscle import MuscleLaw  # noqa: E402
from hop_ros.nodes.actuator import ActuatorNode  # noqa: E402
from hop_ros.interfaces import (ACTIVATION_TOPIC, COMMAND_QOS, FORCE_TOPIC,  # noqa: E402
                                STATE_QOS, STATE_TOPIC)
from hop_ros.nodes.common import profile, time_msg  # noqa: E402
from hop_ros.nodes.simulator import SimulatorNode  # noqa: E402


@pytest.mark.parametrize('node, args, expected', [
    ('actuator', ['-p', 'fl_model:=bogus'],
     ["fl_model='bogus'", 'constant, linear, hill']),
    ('actuator', ['-p', 'fv_model:=Hill'], ["fv_model='Hill'", 'constant, linear, hill']),
    ('actuator', ['-p', 'Lopt:=1.5'], ['Lopt=1.5', 'L0']),
    ('simulator', ['-p', 'mode:=fast'], ["mode='fast'", 'lockstep, realtime']),
    ('simulator', ['-p', 'release_height:=3.0'], ['release_height', '3.0']),
    ('activation_pattern', ['-p', 'pattern_file:=/nonexistent/p.yaml'],
     ['/nonexistent/p.yaml', 'cannot read']),
])
def test_bad_startup_parameter_exits_nonzero(tools, node_proc, spawn, node, args, expected):
    proc = node_proc(node, *args)
    status = tools.wait_exit(proc, timeout=20.0)
    out = spawn.output(proc)
    assert status not in (None, 0), out
    errors = [line for line in out.splitlines() if 'ERROR' in line]
    assert len(errors) == 1, out
    for text in expected:
        assert text in errors[0], errors[0]
    assert 'Traceback' not in out


class Prober:
    """Plays the simulator's part against an actuator process: state in, force out."""

    def __init__(self, tools, context):
        self.tools = tools
        self.node = rclpy.create_node('prober', context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.state_pub = self.node.create_publisher(JointState, STATE_TOPIC, profile(STATE_QOS))
        self.act_pub = self.node.create_publisher(Float64, ACTIVATION_TOPIC, profile(COMMAND_QOS))
        self.answers = {}
        self.node.create_subscription(JointState, FORCE_TOPIC, self._on_force, profile(COMMAND_QOS))
        self.k = 0

    def _on_force(self, msg):
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.answers[ns] = (msg.position[0], msg.effort[0])

    def wait_matched(self):
        ok = self.tools.spin_until(self.executor, lambda: (
            self.state_pub.get_subscription_count() >= 1
            and self.act_pub.get_subscription_count() >= 1
            and self.node.count_publishers(FORCE_TOPIC) >= 1))
        assert ok, 'actuator did not appear'

    def activation(self, a: float):
        self.act_pub.publish(Float64(data=a))

    def answered_with(self, a: float) -> tuple[float, float] | None:
        """States until one is answered with activation ``a``, as (a, force); None if none is
        within tools.WAIT. The activation and the states are two topics with no common order,
        so the answers to the first states may still have the activation before."""
        deadline = time.monotonic() + self.tools.WAIT
        while time.monotonic() < deadline:
            answer = self.state()
            if answer[0] == a:
                return answer
        return None

    def state(self, y=0.95, v=-0.5):
        self.k += 1
        ns = self.k * 1_000_000
        msg = JointState(name=['hopper'], position=[y], velocity=[v], effort=[0.0])
        msg.header.stamp = time_msg(ns)
        self.state_pub.publish(msg)
        assert self.tools.spin_until(self.executor, lambda: ns in self.answers)
        return self.answers[ns]

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()


def test_activation_validation(tools, node_proc, spawn, ros_context):
    """NaN/inf rejected (throttled log, last valid kept); outside [0, 1] clamped with a warning;
    the force is the model's for the activation used."""
    proc = node_proc('actuator')
    prober = Prober(tools, ros_context)
    try:
        prober.wait_matched()
        law = MuscleLaw('hill', 'hill')
        prober.activation(0.3)
        assert prober.answered_with(0.3) == (0.3, law.force(0.3, 0.95, -0.5))

        for bad in [math.nan] * 10 + [math.inf, -math.inf]:
            prober.act_pub.publish(Float64(data=bad))
        prober.activation(math.nan)
        # Rejected (the log says so), and whenever they arrive, the answers keep 0.3.
        assert tools.wait_output(spawn, proc, 'rejected', executor=prober.executor)
        assert prober.state()[0] == 0.3

        prober.activation(1.7)
        assert prober.answered_with(1.0)
        prober.activation(-0.2)
        assert prober.answered_with(0.0)
        # (its warning falls in the 1 s throttle window of the 1.7 one)
        assert tools.wait_output(spawn, proc, 'clamped to 1', executor=prober.executor)
    finally:
        prober.close()
    out = spawn.output(proc)
    rejected = [line for line in out.splitlines() if 'rejected' in line]
    assert 1 <= len(rejected) < 13, out      # 13 bad values sent within well under a second
    assert "activation=nan" in rejected[0] and 'keeping 0.3' in rejected[0]
    assert 'activation=1.7 outside [0, 1]; clamped to 1' in out


def test_runtime_parameter_changes(tools, ros_context):
    """Over the parameter service: a bad law or inconsistent Table 1 value is refused with the
    reason; a good change is applied."""
    actuator = ActuatorNode(context=ros_context)
    client_node = rclpy.create_node('param_client', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(actuator)
    executor.add_node(client_node)
    try:
        client = AsyncParameterClient(client_node, 'actuator')
        assert tools.spin_until(executor, lambda: client.services_are_ready())

        def set_one(name, value):
            future = client.set_parameters([Parameter(name, value=value)])
            assert tools.spin_until(executor, future.done)
            return future.result().results[0]

        result = set_one('fl_model', 'quadratic')
        assert not result.successful
        assert "fl_model='quadratic'" in result.reason
        assert 'constant, linear, hill' in result.reason
        result = set_one('Lopt', 1.2)
        assert not result.successful and 'Lopt' in result.reason
        result = set_one('Fmax', -5.0)           # outside the descriptor's range
        assert not result.successful
        assert actuator.get_parameter('fl_model').value == 'hill'

        result = set_one('fv_model', 'linear')
        assert result.successful
        assert actuator._law.name == 'M[hill,linear]'
    finally:
        for node in (actuator, client_node):
            executor.remove_node(node)
            node.destroy_node()


def test_killed_actuator_stalls_then_resumes(tools, node_proc, spawn, observer):
    """SIGKILL the actuator: the lockstep simulator warns and waits; a new actuator resumes it."""
    obs, executor = observer
    fixed = ['-p', 'fl_model:=constant', '-p', 'fv_model:=constant',
             '-p', 'initial_activation:=1.0']
    act = node_proc('actuator', *fixed, label='actuator1')
    sim = node_proc('simulator', '-p', 'step_timeout:=0.5', '-p', 'release_height:=1.1',
                    '-p', 'wait_for_nodes:=[actuator]')
    assert tools.spin_until(executor, lambda: len(obs.apexes) >= 2)
    spawn.kill(act)
    assert tools.wait_output(spawn, sim, 'lockstep stalled', executor=executor)
    stalled_at = len(obs.apexes)

    node_proc('actuator', *fixed, label='actuator2')
    assert tools.spin_until(executor, lambda: len(obs.apexes) >= stalled_at + 2)
    assert tools.wait_output(spawn, sim, 'lockstep resumed', executor=executor)
    # Constant force (A = 1, Fv constant): the stall did not change the physics.
    assert all(abs(h - 1.1) < 1e-9 for h in obs.apexes)
    assert sim.poll() is None


@pytest.mark.serial
def test_realtime_mode_runs_on_wall_clock(tools, ros_context):
    """Realtime: paced by a timer, the held force used when late; ends at max_sim_time."""
    sim = SimulatorNode(context=ros_context, parameter_overrides=[
        Parameter('mode', value='realtime'), Parameter('max_sim_time', value=0.5),
        Parameter('release_height', value=1.1)])
    act = ActuatorNode(context=ros_context, parameter_overrides=[
        Parameter('fl_model', value='constant'), Parameter('fv_model', value='constant'),
        Parameter('initial_activation', value=1.0)])
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, act):
        executor.add_node(node)
    try:
        assert tools.spin_until(executor, sim.done.done)
        assert sim.step == 500
        assert sim.done.result() == 'sim time 0.5 s'
        # The drop from 1.1 m lands after 141 ms and a stance follows: forces were applied.
        assert act.answers > 0
    finally:
        for node in (sim, act):
            executor.remove_node(node)
            node.destroy_node()


def test_release_below_the_params_file_L0_is_a_startup_error(ros_context, tmp_path):
    """The descriptor's range cannot know L0: the node checks release_height >= L0 itself, at
    startup as at runtime."""
    from hop_ros.nodes.common import StartupError

    params = tmp_path / 'params.yaml'
    params.write_text('params:\n  L0: 1.2\n', encoding='utf-8')
    with pytest.raises(StartupError, match=r'release_height=1\.1: expected >= L0 = 1\.2 m'):
        SimulatorNode(context=ros_context, parameter_overrides=[
            Parameter('params_file', value=str(params)), Parameter('release_height', value=1.1)])
    sim = SimulatorNode(context=ros_context, parameter_overrides=[
        Parameter('params_file', value=str(params)), Parameter('release_height', value=1.3)])
    try:
        result = sim.set_parameters([Parameter('release_height', value=1.15)])[0]
        assert not result.successful and 'expected >= L0 = 1.2 m' in result.reason
        assert sim.set_parameters([Parameter('release_height', value=1.25)])[0].successful
    finally:
        sim.destroy_node()
