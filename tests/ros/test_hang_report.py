"""What a test shows of a child that hangs: Spawner.abort's native and Python stacks.

A runner that printed nothing for 90 s in CI was found sitting in rclpy's ``Node()``; Python's
stacks end at that call into C. The native ones name the lock or wait inside the middleware.
"""

from __future__ import annotations

import shutil
import sys
import textwrap

import pytest

pytest.importorskip('rclpy')
# An abort ends a participant as a SIGKILL does (see test_shm_cleanup): alone, and last.
pytestmark = [pytest.mark.serial, pytest.mark.kills_participants]

from _suite_helpers import wait_for_text  # noqa: E402

# A node that says it is ready, then blocks in C (a read of a pipe nobody writes), as a hang does.
STUCK_NODE = textwrap.dedent('''
    import os, rclpy
    rclpy.init()
    node = rclpy.create_node('stuck')
    print('ready', flush=True)
    read_end, _ = os.pipe()
    os.read(read_end, 1)
''')


def test_an_aborted_child_shows_its_native_and_python_stacks(spawn):
    proc = spawn([sys.executable, '-c', STUCK_NODE], name='stuck')
    assert wait_for_text(spawn, proc, 'ready', timeout=60), spawn.output(proc)
    spawn.abort(proc)
    out = spawn.output(proc)
    assert proc.poll() is not None, out
    # faulthandler's report of the main thread, at the line that blocks.
    assert 'Fatal Python error: Aborted' in out and 'line 7' in out, out
    if shutil.which('gdb') is None:
        assert '[native stacks: no gdb on PATH]' in out, out
    else:
        assert f'[native stacks of {proc.pid}]' in out, out
        # The main thread's read, and the middleware's own threads.
        assert '__libc_read' in out or ' read (' in out, out
        assert 'eprosima' in out, out
