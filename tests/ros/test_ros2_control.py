"""The actuator in ros2_control's shape: /joint_states in, Float64MultiArray commands out.

A foreign loop (a plain rclpy node, as a robot driver with joint_state_broadcaster and a
forward_command_controller would be) speaks only that form; the actuator process answers each
joint state with the muscle force of its law. The simulator accepts the same command form.
"""

from __future__ import annotations

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64, Float64MultiArray  # noqa: E402

from hop_ros.interfaces import (ACTIVATION_TOPIC, COMMAND_QOS, CONTROLLER_COMMAND_TOPIC,  # noqa: E402
                                JOINT_STATES_TOPIC, STATE_QOS)
from hop_ros.model.muscle import MuscleLaw  # noqa: E402
from hop_ros.nodes.common import profile  # noqa: E402

STATES = [(1.0, -1.0), (0.97, -0.6), (0.95, 0.0), (0.96, 0.4), (0.99, 1.1)]


def test_foreign_ros2_control_loop_gets_the_muscle_force(tools, node_proc, spawn, ros_context):
    actuator = node_proc('actuator', '-p', 'fl_model:=linear', '-p', 'fv_model:=hill',
                         '-p', f'state_topic:={JOINT_STATES_TOPIC}', '-p', 'joint_name:=hopper',
                         '-p', 'command_form:=float64_multi_array',
                         '-p', 'activation_source:=latest')
    node = rclpy.create_node('robot_driver', context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    commands: list[list[float]] = []
    states = node.create_publisher(JointState, JOINT_STATES_TOPIC, profile(STATE_QOS))
    activation = node.create_publisher(Float64, ACTIVATION_TOPIC, profile(COMMAND_QOS))
    node.create_subscription(Float64MultiArray, CONTROLLER_COMMAND_TOPIC,
                             lambda m: commands.append(list(m.data)), profile(COMMAND_QOS))
    try:
        assert tools.spin_until(executor, lambda: states.get_subscription_count() >= 1
                                and activation.get_subscription_count() >= 1
                                and node.count_publishers(CONTROLLER_COMMAND_TOPIC) >= 1
                                or actuator.poll() is not None), spawn.output(actuator)
        assert tools.wait_output(spawn, actuator, 'actuator ready', executor=executor)
        activation.publish(Float64(data=0.75))
        # The activation travels on its own topic; the first answer that uses it marks it in.
        probe = JointState(name=['hip', 'hopper'], position=[0.3, 0.98], velocity=[0.0, -0.5])
        law = MuscleLaw('linear', 'hill')
        want_probe = law.force(0.75, 0.98, -0.5)
        assert tools.spin_until(executor, lambda: commands and commands[-1] == [want_probe]
                                or (states.publish(probe) or False))
        commands.clear()
        for y, v in STATES:
            # Another joint first: the actuator must pick its joint by name.
            states.publish(JointState(name=['hip', 'hopper'], position=[0.3, y],
                                      velocity=[5.0, v], effort=[0.0, 0.0]))
        expected = [[law.force(0.75, y, v)] for y, v in STATES]
        assert want_probe not in [e[0] for e in expected]
        assert tools.spin_until(executor, lambda: commands[-len(STATES):] == expected), commands
        # Before them, only the answers to probes that were still in flight when the first
        # answer with the activation came back.
        assert all(c == [want_probe] for c in commands[:-len(STATES)]), commands
    finally:
        executor.remove_node(node)
        node.destroy_node()


def test_simulator_accepts_the_ros2_control_command_form(tools, ros_context, pattern_file):
    """A lockstep run commanded by Float64MultiArray hops exactly as one with stamped forces."""
    from hop_ros.nodes.activation_pattern import ActivationPatternNode
    from hop_ros.nodes.actuator import ActuatorNode
    from hop_ros.nodes.simulator import SimulatorNode

    pattern = pattern_file('hill', 'hill')
    apexes = {}
    for form in ('joint_state', 'float64_multi_array'):
        form_param = Parameter('command_form', value=form)
        sim = SimulatorNode(context=ros_context, parameter_overrides=[
            Parameter('release_height', value=1.1), Parameter('max_hops', value=4), form_param,
            Parameter('wait_for_nodes', value=['actuator', 'activation_pattern'])])
        act = ActuatorNode(context=ros_context, parameter_overrides=[
            form_param, Parameter('activation_source', value='stamped')])
        pat = ActivationPatternNode(context=ros_context, parameter_overrides=[
            Parameter('pattern_file', value=str(pattern))])
        executor = SingleThreadedExecutor(context=ros_context)
        nodes = (sim, act, pat)
        for n in nodes:
            executor.add_node(n)
        try:
            assert tools.spin_until(executor, sim.done.done, timeout=tools.WAIT)
            assert sim.done.result() == '4 apexes'
            apexes[form] = np.array([h for _, h in sim.apexes])
        finally:
            for n in nodes:
                executor.remove_node(n)
                n.destroy_node()
    assert np.array_equal(apexes['joint_state'], apexes['float64_multi_array'])
