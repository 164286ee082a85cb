"""A recorder whose disk fills up stops with one error line and a non-zero status; what it
wrote before stays recoverable."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip('rclpy')

from std_msgs.msg import String  # noqa: E402

from _waiting import wait_for  # noqa: E402
from hop_ros.bag.reader import read_bag  # noqa: E402


@pytest.fixture
def small_disk(tmp_path):
    """A 256 KiB tmpfs (needs the right to mount; skipped where there is none)."""
    mnt = tmp_path / 'small'
    mnt.mkdir()
    res = subprocess.run(['mount', '-t', 'tmpfs', '-o', 'size=256k', 'tmpfs', str(mnt)],
                         capture_output=True, text=True, timeout=10)
    if res.returncode != 0:
        pytest.skip(f'cannot mount a small tmpfs here ({res.stderr.strip() or res.returncode})')
    try:
        yield mnt
    finally:
        subprocess.run(['umount', '-l', str(mnt)], capture_output=True, timeout=10)


def test_disk_full_stops_the_recorder_cleanly(spawn, child_env, ros_context, small_disk):
    bag = small_disk / 'bag'
    rec = spawn([sys.executable, '-m', 'hop_ros.nodes.recorder', '-o', str(bag),
                 '--topics', '/flood', '--compression', 'none', '--chunk-size', '20000'],
                name='recorder', env=child_env)
    node = rclpy.create_node('flood', context=ros_context)
    try:
        pub = node.create_publisher(String, '/flood', 100)
        assert wait_for(lambda: pub.get_subscription_count() >= 1, 30)
        msg = String(data='x' * 1000)
        deadline = time.monotonic() + 30
        while rec.poll() is None and time.monotonic() < deadline:
            pub.publish(msg)          # ~1 MB/s against 256 KiB of disk
            time.sleep(0.001)
    finally:
        node.destroy_node()
    assert spawn.wait(rec, 30) == 1
    out = spawn.output(rec)
    assert 'Traceback' not in out
    errors = [line for line in out.splitlines() if 'ERROR' in line]
    assert errors and 'No space left on device' in errors[0] and str(bag) in errors[0], out
    # The disk is still full (recover writes beside the file), so read the prefix in place.
    readable = list(read_bag(bag, allow_truncated=True))
    assert readable and all(m.topic == '/flood' for m in readable)
