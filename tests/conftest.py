"""Shared fixtures. ROS tests run real rclpy nodes over real DDS, each test in its own domain."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

# Before anything loads rclpy: DDS stays on loopback, and a stray RMW choice cannot kill us.
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
if os.environ.get('RMW_IMPLEMENTATION', 'rmw_fastrtps_cpp') != 'rmw_fastrtps_cpp':
    del os.environ['RMW_IMPLEMENTATION']

from _domains import next_domain  # noqa: E402
from _spawn import Spawner  # noqa: E402
from hop_ros import rosenv  # noqa: E402

# A stuck test process fails its test, with its stacks.
from _watchdog import (pytest_configure, pytest_runtest_protocol,  # noqa: E402,F401
                       pytest_unconfigure)

ROOT = Path(__file__).resolve().parents[1]


def pytest_collection_modifyitems(config, items):
    """Tests that SIGKILL talking participants go last (a stable sort keeps the rest's order)."""
    items.sort(key=lambda item: item.get_closest_marker('kills_participants') is not None)


@pytest.fixture
def ros_domain(monkeypatch) -> int:
    """A domain id of this test's own, also set in os.environ for in-process rclpy contexts."""
    domain = next_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    return domain


@pytest.fixture
def ros_context(ros_domain, spawn):
    """An initialised rclpy context on the test's domain, shut down afterwards.

    Set up after ``spawn``, so shut down before it stops the test's children: the test's
    participant is gone before their endpoints go. Receiving such a removal is one half of the
    Fast DDS 3.2 deadlock (tests/_watchdog.py)."""
    import rclpy

    context = rclpy.Context()
    rosenv.remove_empty_ports()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)


@pytest.fixture
def spawn(ros_domain, tmp_path):
    """spawn(cmd, name=...) -> Popen, in this test's domain; all stopped at teardown."""
    env = rosenv.ros_env(ros_domain, override=True)
    spawner = Spawner(env, tmp_path)
    try:
        yield spawner
    finally:
        spawner.stop_all()


@pytest.fixture(scope='session')
def python() -> str:
    return sys.executable
