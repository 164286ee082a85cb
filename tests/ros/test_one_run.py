"""One run per domain and namespace, for a lone simulator: it looks before it releases anything,
and another run's older description refuses it with one line and exit 2.

(The suite's own check, two `hop-ros suite` in one domain, is in test_suite.py.)
"""

from __future__ import annotations

import os
import time

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from hop_ros.interfaces import DISCOVERY_WINDOW, RUN_INFO_QOS, RUN_INFO_TOPIC  # noqa: E402
from hop_ros.nodes import run_info  # noqa: E402
from hop_ros.nodes.common import profile  # noqa: E402
from hop_ros.nodes.simulator import SimulatorNode  # noqa: E402


def older_run(context):
    """A node publishing the durable description of a run that started a minute ago, as its
    simulator would."""
    node = rclpy.create_node('older_run', context=context)
    info = run_info.new_run('/simulator', mode='lockstep', control_period=1e-3)
    info['started_unix_ns'] -= 60 * 10**9
    node.create_publisher(String, RUN_INFO_TOPIC, profile(RUN_INFO_QOS)).publish(
        run_info.to_msg(info))
    return node


def test_simulator_releases_nothing_before_it_has_looked_for_another_run(tools, ros_context):
    """An older run heard a moment late (as over a slow discovery) still refuses the simulator
    before its release and probe state reach anybody: the other run's events stay unmixed."""
    sim = SimulatorNode(context=ros_context,
                        parameter_overrides=[Parameter('release_height', value=1.1)])
    t0 = time.monotonic()   # the simulator's window began a little earlier, in its construction
    obs = tools.Observer(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    for node in (sim, obs):
        executor.add_node(node)
    other = None
    try:
        # A fifth of the window passes, the simulator's supervisor running every 20 ms: with no
        # window it would have released at its first look.
        while time.monotonic() < t0 + 0.2 * DISCOVERY_WINDOW:
            executor.spin_once(timeout_sec=0.02)
        assert sim.phase == 'waiting' and not obs.events and not obs.states
        other = older_run(ros_context)
        executor.add_node(other)
        assert tools.spin_until(executor, sim.done.done)
        assert sim.exit_status == 2
        assert not obs.events and not obs.states and sim.step == 0
    finally:
        for node in (sim, obs, other):
            if node is not None:
                executor.remove_node(node)
                node.destroy_node()


def test_lone_simulator_beside_another_run_exits_2_with_one_line(tools, ros_context, node_proc,
                                                                spawn, ros_domain):
    """`python -m hop_ros.nodes.simulator` where another run is: exit 2, one error line naming
    the domain, the other simulator and how to choose another domain or namespace."""
    other = older_run(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(other)
    try:
        proc = node_proc('simulator')
        tools.spin_until(executor, lambda: proc.poll() is not None)
        out = spawn.output(proc)
        assert proc.poll() == 2, out
        errors = [line for line in out.splitlines() if 'ERROR' in line]
        assert len(errors) == 1, out
        assert f'domain {ros_domain}' in errors[0] and f'pid {os.getpid()}' in errors[0]
        assert 'ROS_DOMAIN_ID' in errors[0] and '__ns:=' in errors[0]
        assert 'Traceback' not in out
    finally:
        executor.remove_node(other)
        other.destroy_node()
