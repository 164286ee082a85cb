"""A bound on each test, kept by a process of its own: a stuck test process fails its test.

In Fast DDS 3.2's deadlock between a receive thread and the event thread (docs/testing.md) the
test's main thread blocks in C code that holds the GIL, so no thread of the test process can act
on a timeout. The watchdog is a child process instead. The test process writes a line to it as
each test starts (the test's id) and ends (an empty line). A test still running after
``HOP_ROS_TEST_BOUND`` seconds (default 420; every wait of a test is bounded well below that)
gets its process's native stacks (gdb) printed and SIGABRT, which prints the Python stacks
(pytest's faulthandler); pytest-xdist reports the test as failed and replaces the worker. The
watchdog ends when its pipe closes, that is with the test process.

A pytest plugin (tests/conftest.py imports its hooks); ``python _watchdog.py PID BOUND`` is the
watchdog, reading the pipe on stdin.
"""

from __future__ import annotations

import math
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

BOUND_VARIABLE = 'HOP_ROS_TEST_BOUND'
DEFAULT_BOUND = 420.0   # [s] one test's setup, call and teardown


class Watchdog:
    """The test process's end of the pipe."""

    def __init__(self, bound: float) -> None:
        self._proc = subprocess.Popen(
            [sys.executable, str(Path(__file__).resolve()), str(os.getpid()), repr(bound)],
            stdin=subprocess.PIPE, close_fds=True)

    def start(self, nodeid: str) -> None:
        self._send(nodeid.replace('\n', ' ') + '\n')

    def end(self) -> None:
        self._send('\n')

    def _send(self, line: str) -> None:
        try:
            self._proc.stdin.write(line.encode())
            self._proc.stdin.flush()
        except (BrokenPipeError, ValueError):
            pass   # the watchdog is gone: the tests run unbounded, as without one

    def close(self) -> None:
        self._proc.stdin.close()
        self._proc.wait(10)


WATCHDOG = pytest.StashKey[Watchdog]()


def pytest_configure(config):
    value = os.environ.get(BOUND_VARIABLE, str(DEFAULT_BOUND))
    try:
        bound = float(value)
    except ValueError:
        bound = math.nan
    if not bound > 0:
        raise pytest.UsageError(f'{BOUND_VARIABLE}={value!r}: expected seconds, a number > 0')
    config.stash[WATCHDOG] = Watchdog(bound)


def pytest_unconfigure(config):
    watchdog = config.stash.get(WATCHDOG, None)
    if watchdog is not None:
        watchdog.close()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_protocol(item, nextitem):
    watchdog = item.config.stash[WATCHDOG]
    watchdog.start(item.nodeid)
    try:
        yield
    finally:
        watchdog.end()


def _watch(pid: int, bound: float) -> None:
    running, deadline, buf = None, None, b''
    while True:
        wait = None if deadline is None else max(0.0, deadline - time.monotonic())
        ready, _, _ = select.select([0], [], [], wait)
        if ready:
            chunk = os.read(0, 4096)
            if not chunk:
                return
            *lines, buf = (buf + chunk).split(b'\n')
            for line in lines:
                running = line.decode(errors='replace') or None
                deadline = time.monotonic() + bound if running else None
        elif running is not None:
            from _spawn import native_stacks

            os.write(2, (f'\n{running}: still running after {bound:g} s; its test process '
                         f'({pid}) is stuck. Its stacks:\n' + native_stacks([pid])).encode())
            os.kill(pid, signal.SIGABRT)
            return


if __name__ == '__main__':
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is pytest's; the pipe's EOF ends this
    _watch(int(sys.argv[1]), float(sys.argv[2]))
