"""The per-test bound (tests/_watchdog.py): a test stuck in C code, holding the GIL, fails.

That is how Fast DDS 3.2's deadlock holds a test process (docs/testing.md): no Python thread
of it runs again, so only a process beside it can end the test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
STUCK = textwrap.dedent('''
    import ctypes

    def test_stuck_in_c():
        ctypes.PyDLL(None).sleep(300)   # PyDLL keeps the GIL, as the deadlocked call does

    def test_after_it():
        pass
''')


@pytest.mark.parametrize('workers', [[], ['-n', '1']], ids=['one process', 'xdist'])
def test_a_stuck_test_fails_with_its_stacks_and_the_next_one_runs(tmp_path, workers):
    (tmp_path / 'test_stuck.py').write_text(STUCK)
    env = {**os.environ, 'PYTHONPATH': str(TESTS), 'HOP_ROS_TEST_BOUND': '3'}
    # Bounded far below the stuck call's 300 s: a watchdog that never fires fails here.
    run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider',
                          '-p', '_watchdog', *workers, 'test_stuck.py'],
                         cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    out = run.stdout + run.stderr
    assert 'test_stuck.py::test_stuck_in_c: still running after 3 s' in out, out
    assert 'Fatal Python error: Aborted' in out and 'test_stuck_in_c' in out, out
    if shutil.which('gdb') is None:
        assert '[native stacks: no gdb on PATH]' in out, out
    else:
        assert '[native stacks of ' in out and 'nanosleep' in out, out   # the stuck call
    if workers:
        # xdist counts the test as failed, replaces the worker and goes on.
        assert run.returncode == 1 and '1 failed, 1 passed' in out, out
    else:
        assert run.returncode == -6, out
