"""Fixtures of the node tests: pattern files, node processes, an in-process observer, waits.

Everything runs over real DDS in the test's own domain (tests/conftest.py: ros_domain, spawn).
Waits are bounded (WAIT) and never asserted on as timings.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64  # noqa: E402

from _suite_helpers import ramp_genes, spin_until  # noqa: E402
from hop_ros.model.activation import Pattern, save_pattern  # noqa: E402
from hop_ros.interfaces import (APEX_TOPIC, COMMAND_QOS, EVENT_QOS, EVENT_TOPIC,  # noqa: E402
                                FORCE_TOPIC, STATE_QOS, STATE_TOPIC)
from hop_ros.nodes.common import profile, stamp_ns  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
WAIT = 30.0   # [s] upper bound of any wait; a test that needs it has failed anyway


@pytest.fixture
def pattern_file(tmp_path):
    """pattern_file(fl, fv, genes=None) -> path of a pattern YAML (default: the ramp)."""
    def make(fl: str, fv: str, genes=None, release_height: float = 1.1) -> Path:
        genes = ramp_genes() if genes is None else np.asarray(genes, dtype=float)
        pattern = Pattern(fl=fl, fv=fv, activation=tuple(float(g) for g in genes),
                          release_height=release_height, provenance={'kind': 'test'})
        return save_pattern(pattern, tmp_path / f'{fl}_{fv}_{len(list(tmp_path.iterdir()))}.yaml')
    return make


@pytest.fixture
def node_proc(spawn):
    """node_proc(name, *ros_args) -> Popen of ``python -m hop_ros.nodes.<name> --ros-args ...``.

    The node's default config/<name>.yaml is loaded first, so the files are exercised too.
    """
    env = dict(spawn.env)
    env['PYTHONPATH'] = os.pathsep.join([str(ROOT)] + [p for p in env.get('PYTHONPATH', '')
                                                       .split(os.pathsep) if p])

    def start(name: str, *ros_args: str, params_file: bool = True, label: str | None = None):
        cmd = [sys.executable, '-m', f'hop_ros.nodes.{name}', '--ros-args']
        if params_file:
            cmd += ['--params-file', str(ROOT / 'config' / f'{name}.yaml')]
        cmd += list(ros_args)
        return spawn(cmd, name=label or name, env=env)
    return start


class Observer(Node):
    """Records what the loop publishes: apexes, events, states, forces."""

    def __init__(self, context, states: bool = True):
        super().__init__('observer', context=context)
        self.apexes: list[float] = []
        self.events: list[tuple[str, float, int]] = []
        self.states: list[tuple[int, float, float, float]] = []
        self.forces: list[tuple[int, float, float]] = []
        self.create_subscription(Float64, APEX_TOPIC, lambda m: self.apexes.append(m.data),
                                 profile(EVENT_QOS))
        self.create_subscription(JointState, EVENT_TOPIC, self._on_event, profile(EVENT_QOS))
        # Volatile: a check of the forces must wait until this has matched the actuator.
        self.force_sub = self.create_subscription(JointState, FORCE_TOPIC, self._on_force,
                                                  profile(COMMAND_QOS))
        if states:
            self.create_subscription(JointState, STATE_TOPIC, self._on_state, profile(STATE_QOS))

    def _on_event(self, msg):
        self.events.append((msg.name[0], msg.position[0], stamp_ns(msg.header.stamp)))

    def _on_state(self, msg):
        self.states.append((stamp_ns(msg.header.stamp), msg.position[0], msg.velocity[0],
                            msg.effort[0]))

    def _on_force(self, msg):
        self.forces.append((stamp_ns(msg.header.stamp), msg.position[0], msg.effort[0]))


def wait_exit(proc, timeout: float = WAIT) -> int | None:
    try:
        return proc.wait(timeout)
    except Exception:  # noqa: BLE001 - subprocess.TimeoutExpired: still running
        return None


def wait_output(spawn, proc, text: str, timeout: float = WAIT, executor=None) -> bool:
    """Until ``text`` appears in the process's log (spinning ``executor`` meanwhile)."""
    deadline = time.monotonic() + timeout
    while text not in spawn.output(proc):
        if time.monotonic() > deadline:
            return False
        if executor is not None:
            executor.spin_once(timeout_sec=0.05)
        else:
            time.sleep(0.05)
    return True


@pytest.fixture
def observer(ros_context):
    node = Observer(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    try:
        yield node, executor
    finally:
        executor.remove_node(node)
        node.destroy_node()


@pytest.fixture
def tools():
    """The helpers above for the test modules (a conftest is not importable by name here:
    tests/conftest.py shares the module name)."""
    return SimpleNamespace(WAIT=WAIT, Observer=Observer, spin_until=spin_until,
                           wait_exit=wait_exit, wait_output=wait_output, ramp_genes=ramp_genes)
