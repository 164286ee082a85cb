"""An empty Fast DDS port file, as a participant killed while creating its port leaves one.

The next participant that takes that port number waits for it forever inside
boost::interprocess (a stress round's simulator hung in ``Node()`` so, 40 minutes after the
file was left); every process of ours removes such files before it makes its participant
(``rosenv.remove_empty_ports``).
"""

from __future__ import annotations

import os
import sys

import pytest

pytest.importorskip('rclpy')

from _domains import next_domain  # noqa: E402
from _suite_helpers import child_env, wait_for_text  # noqa: E402
from hop_ros import rosenv  # noqa: E402

OLD = rosenv.EMPTY_PORT_AGE + 60


def _file(path, age: float, content: bytes = b''):
    path.write_bytes(content)
    t = path.stat().st_mtime - age
    os.utime(path, (t, t))
    return path


def test_only_old_empty_unheld_ports_are_removed(tmp_path):
    stale = _file(tmp_path / 'fastdds_port24411', OLD)
    jazzy = _file(tmp_path / 'fastrtps_port24413', OLD)
    fresh = _file(tmp_path / 'fastdds_port24415', 0)          # its creator may be sizing it
    sized = _file(tmp_path / 'fastdds_port24417', OLD, b'x' * 64)
    lock = _file(tmp_path / 'fastdds_port24419_el', OLD)      # a port's lock file is empty
    segment = _file(tmp_path / 'fastdds_0123456789abcdef', OLD)
    held = _file(tmp_path / 'fastdds_port24421', OLD)
    with open(held, 'rb'):
        removed = rosenv.remove_empty_ports(str(tmp_path))
    assert sorted(removed) == sorted([str(stale), str(jazzy)])
    assert all(p.exists() for p in (fresh, sized, lock, segment, held))


def _participant0_ports(domain: int) -> list[str]:
    """The port files of participant 0 of ``domain`` (Fast DDS 3's and 2's names): what the
    first participant there takes."""
    base = 7400 + 250 * domain
    return [f'/dev/shm/{prefix}_port{base + offset}' for prefix in ('fastdds', 'fastrtps')
            for offset in (10, 11)]


def test_a_node_starts_beside_an_empty_port_of_its_own_number(spawn):
    # A domain of this test process whose ports have no file yet (Fast DDS leaves a port's
    # file behind it; a quarter of the domains had one here).
    domain = next(d for d in (next_domain() for _ in range(rosenv.DOMAIN_RANGE[1]))
                  if not any(os.path.exists(f) for f in _participant0_ports(d)))
    files = _participant0_ports(domain)
    try:
        for f in files:
            open(f, 'wb').close()
            os.utime(f, (os.stat(f).st_mtime - OLD,) * 2)
        proc = spawn([sys.executable, '-m', 'hop_ros.nodes.actuator'], name='actuator',
                     env={**child_env(spawn.env), 'ROS_DOMAIN_ID': str(domain)})
        assert wait_for_text(spawn, proc, 'actuator ready', 60), spawn.output(proc)
    finally:
        for f in files:
            try:
                if os.stat(f).st_size == 0:
                    os.unlink(f)
            except OSError:
                pass
